# AMASC bench scenario (seed 001 §4.2–4.3): the AMASC plant (Table 3 values, bench springs a1 = 3000 N/m,
# Full mode: motor torque drives the motor, the leg is free), the stiffness scheduler and the eqs. (6)–(9)
# set-point law, chained in lockstep (plant -> scheduler -> set-point law -> plant), recorded to bags/.
# Default: tuned K* = K_eff(0.08 m), set-point x2* stepped from 0 to 0.01 m at 0.5 s (Fig. 13(a)).
#   scripts/in-netns.sh target/release/tendon launch launch-configs/amasc_bench.yaml
# Args: sim_duration_s, springs (bench | running), plant_mode (full | linear | leg_imposed | bench),
# initial_pretension_m, record, bag_dir. Send K* steps with a StiffnessCommand on /amasc/stiffness_command
# (examples/rclpy/amasc_stiffness_steps.py, `tendon topic pub`).
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: bag_dir, default: ../bags/}
  - arg: {name: sim_duration_s, default: "2.0"}
  - arg: {name: springs, default: bench}
  - arg: {name: fiberglass_rate_n_per_m, default: "3000.0"}
  - arg: {name: plant_mode, default: full}
  - arg: {name: initial_pretension_m, default: "0.08"}
  - node:
      exec: amasc_plant
      name: plant
      namespace: /amasc
      on_exit: shutdown
      param:
        - {name: mode, value: lockstep}
        - {name: plant_rate_hz, value: 5000.0}
        - {name: publish_rate_hz, value: 1000.0}
        - {name: command_rate_hz, value: 1000.0}
        - {name: sim_duration_s, value: $(var sim_duration_s)}
        - {name: plant_mode, value: $(var plant_mode)}
        - {name: springs, value: $(var springs)}
        - {name: initial_pretension_m, value: $(var initial_pretension_m)}
        - {name: lockstep.startup_min_ready, value: 2}
        - {name: lockstep.safe_command, value: hold_last}
  - node:
      exec: stiffness_scheduler_node
      name: stiffness_scheduler
      namespace: /amasc
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: profile, value: direct}
        - {name: fiberglass_rate_n_per_m, value: $(var fiberglass_rate_n_per_m)}
        - {name: direct.time_s, value: [0.0, 0.5]}
        - {name: direct.stiffness_n_per_m, value: [0.0, 0.0]}
        - {name: direct.damping_n_s_per_m, value: [38.0, 38.0]}
        - {name: direct.setpoint_m, value: [0.0, 0.01]}
        - {name: direct.ramp_time_s, value: [0.0, 0.0]}
  - node:
      exec: amasc_setpoint_node
      name: setpoint_controller
      namespace: /amasc
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: impedance_source, value: upstream}
        - {name: fiberglass_rate_n_per_m, value: $(var fiberglass_rate_n_per_m)}
duration_s: 300.0
record:
  enabled: $(var record)
  topics: [/amasc/state, /amasc/command, /amasc/impedance, /amasc/status, /diagnostics]
  output: $(var bag_dir)
