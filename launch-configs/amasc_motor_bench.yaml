# AMASC Fig. 13(b) bench: motor position imposed (plant_mode bench, `imposed.*`: a multisine by default),
# leg free, pretension held by the set-point node (impedance_source fixed). Lockstep, recorded.
#   scripts/in-netns.sh target/release/tendon launch launch-configs/amasc_motor_bench.yaml initial_pretension_m:=0.10
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: bag_dir, default: ../bags/}
  - arg: {name: sim_duration_s, default: "12.0"}
  - arg: {name: initial_pretension_m, default: "0.08"}
  - node:
      exec: amasc_plant
      name: plant
      namespace: /amasc
      on_exit: shutdown
      param:
        - {name: mode, value: lockstep}
        - {name: sim_duration_s, value: $(var sim_duration_s)}
        - {name: plant_mode, value: bench}
        - {name: initial_pretension_m, value: $(var initial_pretension_m)}
        - {name: imposed.kind, value: multisine}
        - {name: imposed.rms_m, value: 0.002}
        - {name: imposed.f_min_hz, value: 0.5}
        - {name: imposed.f_max_hz, value: 6.0}
        - {name: imposed.period_s, value: 4.0}
        - {name: lockstep.startup_min_ready, value: 1}
  - node:
      exec: amasc_setpoint_node
      name: setpoint_controller
      namespace: /amasc
      param:
        - {name: impedance_source, value: fixed}
        - {name: fixed.pretension_target_m, value: $(var initial_pretension_m)}
duration_s: 300.0
record:
  enabled: $(var record)
  topics: [/amasc/state, /amasc/command, /amasc/status, /diagnostics]
  output: $(var bag_dir)
