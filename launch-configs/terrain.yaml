# Issue 6 experiment 4 (seed 001 §2): the AMASC hopper running at 1 m/s from rigid ground (1e6 N/m, 2000 N s/m)
# onto soft ground (3e4 N/m, 350 N s/m) at x = 4 m. The full graph, four processes in chained lockstep:
# plant -> stiffness_scheduler (profile terrain) -> raibert -> AMASC set-point law -> plant.
# Terrain adaptation (adaptation:=true, default): the scheduler estimates the ground stiffness from each stance
# (raibert::schedule) and, from lift-off on (flight only), commands the leg stiffness that keeps leg and ground
# in series at 1e4 N/m; adaptation:=false keeps the leg command at K_s* = 1e4 N/m (same graph).
#   scripts/in-netns.sh target/release/tendon launch launch-configs/terrain.yaml [adaptation:=false]
# Args as hopper.yaml. Other grounds: -p plant:terrain.x_start_m=[0.0,4.0] -p plant:terrain.stiffness_n_per_m=[...]
# (also terrain.damping_n_s_per_m, terrain.friction; one entry per segment).
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: bag_dir, default: ../bags/}
  - arg: {name: sim_duration_s, default: "14.0"}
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
        - {name: terrain.x_start_m, value: [0.0, 4.0]}
        - {name: terrain.stiffness_n_per_m, value: [1.0e6, 3.0e4]}
        - {name: terrain.damping_n_s_per_m, value: [2000.0, 350.0]}
        - {name: terrain.friction, value: [0.8, 0.8]}
        - {name: lockstep.startup_min_ready, value: 3}
        - {name: lockstep.safe_command, value: hold_last}
  - node:
      exec: raibert_node
      name: raibert
      namespace: /hopper
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: knee, value: amasc}
        - {name: stiffness_source, value: upstream}
        - {name: command.forward_speed_m_per_s, value: $(var speed_m_per_s)}
        - {name: command.apex_height_m, value: $(var apex_height_m)}
  - node:
      exec: stiffness_scheduler_node
      name: stiffness_scheduler
      namespace: /hopper
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: profile, value: terrain}
        - {name: terrain.enabled, value: $(var adaptation)}
        - {name: terrain.target_series_stiffness_n_per_m, value: 10000.0}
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
  topics: [/hopper/state, /hopper/command, /hopper/knee/impedance, /hopper/knee/command, /hopper/leg_stiffness, /diagnostics]
  output: $(var bag_dir)
