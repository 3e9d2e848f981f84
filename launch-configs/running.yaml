# Issue 6 experiment 2 (seed 001 §4.3): the AMASC hopper of hopper.yaml running, 1.0 m/s commanded from t = 0
# (starting at 1.0 m/s), speed and apex changed while it runs from examples/rclpy/hopper_speed_height.py
# (tendon_msgs/HopCommand on /hopper/hop_command). Same graph as hopper.yaml (plant -> raibert -> AMASC set-point law).
#   scripts/in-netns.sh sh -c 'target/release/tendon launch launch-configs/running.yaml sim_duration_s:=30 & \
#       .venv/bin/python3 examples/rclpy/hopper_speed_height.py --speeds 1.0,0.5,1.5 --hold-s 10; wait'
# Args as hopper.yaml.
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: bag_dir, default: ../bags/}
  - arg: {name: sim_duration_s, default: "20.0"}
  - arg: {name: speed_m_per_s, default: "1.0"}
  - arg: {name: apex_height_m, default: "1.1"}
  - arg: {name: initial_speed_m_per_s, default: "1.0"}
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
        - {name: knee, value: amasc}
        - {name: initial.forward_speed_m_per_s, value: $(var initial_speed_m_per_s)}
        - {name: lockstep.startup_min_ready, value: 2}
        - {name: lockstep.safe_command, value: hold_last}
  - node:
      exec: raibert_node
      name: raibert
      namespace: /hopper
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: knee, value: amasc}
        - {name: stiffness_source, value: internal}
        - {name: command.forward_speed_m_per_s, value: $(var speed_m_per_s)}
        - {name: command.apex_height_m, value: $(var apex_height_m)}
        - {name: controller.schedule.enabled, value: $(var adaptation)}
  - node:
      exec: amasc_setpoint_node
      name: setpoint_controller
      namespace: /hopper
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: impedance_source, value: upstream}
        - {name: fiberglass_rate_n_per_m, value: 30000.0}
        - {name: law.k_eff_model, value: pulley_small_signal}
      remap:
        - {from: state, to: knee/state}
        - {from: impedance, to: knee/impedance}
        - {from: command, to: knee/command}
        - {from: status, to: knee/status}
duration_s: 600.0
record:
  enabled: $(var record)
  topics: [/hopper/state, /hopper/command, /hopper/knee/impedance, /hopper/knee/command, /hopper/hop_command, /diagnostics]
  output: $(var bag_dir)
