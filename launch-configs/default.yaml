# The first closed loop (seed 003): the Bowden-cable SEA plant and its force controller, in lockstep.
# 10 s simulated: a 100 N step at 0.5 s, then a 2 Hz, 100 N sine from 5 s to 10 s.
#   tendon launch launch-configs/default.yaml            (inside a private network namespace: scripts/in-netns.sh)
# The run is recorded into bags/default_<UTC time>/ (repo root; `record:=false` turns it off,
# `bag_dir:=/some/dir/` moves it); the lockstep plant waits for the recorder, stopped last.
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: bag_dir, default: ../bags/}   # relative to this file; a trailing / = a folder for timestamped bags
  - arg: {name: spring, default: medium}        # high | medium | low (seed 003 Table 1)
  - arg: {name: sim_duration_s, default: "10.0"}
  - node:
      exec: plant_simulator
      name: plant
      namespace: /sea
      on_exit: shutdown
      param:
        - {name: mode, value: lockstep}
        - {name: plant_rate_hz, value: 5000.0}
        - {name: publish_rate_hz, value: 1000.0}
        - {name: command_rate_hz, value: 1000.0}
        - {name: clock_rate_hz, value: 100.0}
        - {name: sim_duration_s, value: $(var sim_duration_s)}
        - {name: sea.spring_stiffness_n_per_m, value: $(var spring)}
        - {name: lockstep.safe_command, value: hold_last}
  - node:
      exec: sea_impedance_node
      name: sea_controller
      namespace: /sea
      param:
        - {name: rate_hz, value: 1000.0}
duration_s: 120.0
record:
  enabled: $(var record)
  topics: [/sea/state, /sea/command, /clock, /diagnostics]
  output: $(var bag_dir)
