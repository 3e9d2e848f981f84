# Issue 6 (seed 001 §2, §4.3): the 30 kg planar hopper on its AMASC knee (running springs, a1 = 30 000 N/m),
# hopping in place under the Raibert controller, chained lockstep at 1 kHz (plant 10 kHz RK4 with event
# location): plant -> raibert (hip torque; knee K*, b*, x2*, x3*) -> AMASC set-point law (eqs. 6-9) -> plant.
#   scripts/in-netns.sh target/release/tendon launch launch-configs/hopper.yaml [speed_m_per_s:=0.0] [apex_height_m:=1.1]
# Args: sim_duration_s, speed_m_per_s, apex_height_m, initial_speed_m_per_s, adaptation (the controller's own
# terrain schedule), record, bag_dir. Speed and apex also on /hopper/hop_command (tendon_msgs/HopCommand:
# examples/rclpy/hopper_speed_height.py, `tendon topic pub`) or `tendon param set /hopper/raibert command.*`.
# Across hosts: --host NAME with plant_host, controller_host (both controllers), record_host (default robot).
# Ideal knee: hopper_ideal.yaml; running: running.yaml; rigid -> soft ground: terrain.yaml.
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: plant_host, default: robot}                # host: keys (used only with --host)
  - arg: {name: controller_host, default: robot}
  - arg: {name: record_host, default: robot}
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
      host: $(var plant_host)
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
      host: $(var controller_host)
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
      host: $(var controller_host)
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
  host: $(var record_host)
  topics: [/hopper/state, /hopper/command, /hopper/knee/impedance, /hopper/knee/command, /diagnostics]
  output: $(var bag_dir)
