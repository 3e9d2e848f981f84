# Bad network input (issue 16; `tendon experiment fault_malformed_cdr`): the SEA loop of default.yaml in
# real time, and a rogue participant (tendon_rogue) writing malformed SeaCommand samples on /sea/command
# at rogue_rate_hz from 1 s after it matched the plant's reader, for 3 s: truncated payloads, NaN
# voltages, huge string / sequence lengths. The plant refuses each (counted in its summary as
# undecodable_samples / rejected_commands, logged at 1, 2, 4, ...) and keeps its loop.
#   tendon launch launch-configs/fault_malformed_cdr.yaml      (inside a private network namespace)
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: bag_dir, default: ../bags/}
  - arg: {name: sim_duration_s, default: "6.0"}
  - arg: {name: rogue_kinds, default: "truncated,nan,huge_length,huge_sequence"}
  - arg: {name: rogue_rate_hz, default: "400.0"}
  - node:
      exec: plant_simulator
      name: plant
      namespace: /sea
      on_exit: shutdown
      param:
        - {name: mode, value: realtime}
        - {name: plant_rate_hz, value: 5000.0}
        - {name: publish_rate_hz, value: 1000.0}
        - {name: command_rate_hz, value: 1000.0}
        - {name: clock_rate_hz, value: 100.0}
        - {name: sim_duration_s, value: $(var sim_duration_s)}
        - {name: sea.spring_stiffness_n_per_m, value: medium}
        - {name: lockstep.safe_command, value: hold_last}
  - node:
      exec: sea_impedance_node
      name: sea_controller
      namespace: /sea
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: lockstep, value: false}
  - node:
      exec: tendon_rogue
      name: rogue
      namespace: /sea
      required: false
      param:
        - {name: topic, value: /sea/command}
        - {name: rate_hz, value: $(var rogue_rate_hz)}
        - {name: start_s, value: 1.0}
        - {name: duration_s, value: 3.0}
        - {name: kinds, value: $(var rogue_kinds)}
duration_s: 120.0
record:
  enabled: $(var record)
  topics: [/sea/state, /sea/command, /clock, /diagnostics]
  output: $(var bag_dir)
