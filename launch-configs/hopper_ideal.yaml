# Issue 6 (seed 001 §4.3, Fig. 16): the same hopper and the same Raibert controller as hopper.yaml, with the
# ideal knee spring (stiffness and set-point applied instantly) instead of the AMASC: plant <-> raibert, lockstep.
#   scripts/in-netns.sh target/release/tendon launch launch-configs/hopper_ideal.yaml [speed_m_per_s:=1.0]
# Args as hopper.yaml.
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: bag_dir, default: ../bags/}
  - arg: {name: sim_duration_s, default: "10.0"}
  - arg: {name: speed_m_per_s, default: "0.0"}
  - arg: {name: apex_height_m, default: "1.1"}
  - arg: {name: initial_speed_m_per_s, default: "0.0"}
  - arg: {name: adaptation, default: "true"}
  - node:
      exec: hopper_plant
      name: plant
      namespace: /hopper
      on_exit: shutdown
      param:
        - {name: mode, value: lockstep}
        - {name: plant_rate_hz, value: 10000.0}
        - {name: publish_rate_hz, value: 1000.0}
        - {name: command_rate_hz, value: 1000.0}
        - {name: clock_rate_hz, value: 100.0}
        - {name: sim_duration_s, value: $(var sim_duration_s)}
        - {name: knee, value: ideal}
        - {name: initial.forward_speed_m_per_s, value: $(var initial_speed_m_per_s)}
        - {name: lockstep.startup_min_ready, value: 1}
        - {name: lockstep.safe_command, value: hold_last}
  - node:
      exec: raibert_node
      name: raibert
      namespace: /hopper
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: knee, value: ideal}
        - {name: stiffness_source, value: internal}
        - {name: command.forward_speed_m_per_s, value: $(var speed_m_per_s)}
        - {name: command.apex_height_m, value: $(var apex_height_m)}
        - {name: controller.schedule.enabled, value: $(var adaptation)}
duration_s: 600.0
record:
  enabled: $(var record)
  topics: [/hopper/state, /hopper/command, /diagnostics]
  output: $(var bag_dir)
