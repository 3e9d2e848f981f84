# Seed 002 §VI-C through the stack: trot with a frequency change, the leg variant scheduled by gait
# frequency. CPG (100 Hz, Table I) + planar plant (10 kHz) + stiffness_scheduler_node (profile
# `frequency`) chained in lockstep: plant -> cpg -> scheduler -> plant. The scheduler reads the CPG's
# smoothed f, looks the fastest variant up in the quadruped_sweep table (shipped:
# nodes/cpg/data/sweep_table.json; `table_path:=` for another) once f is steady, tells the plant
# (`leg_variant_command`: each leg changes in its swing) and sends the CPG Table I's preset for it.
#   tendon launch launch-configs/quadruped_schedule.yaml [frequency_hz:=4.0] [switch_frequency_hz:=3.0]
#       [switch_at_s:=2.0] [legs:=S3] [sim_duration_s:=6.0] [objective:=speed|efficiency]
# Default: 4 Hz on S3 (fastest there), at 2 s down to 3 Hz where S1 is fastest (0.43 vs 0.20 m/s).
# `tendon experiment quadruped_stiffness_schedule` runs it against the three fixed variants.
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: bag_dir, default: ../bags/}
  - arg: {name: legs, default: S3}
  - arg: {name: frequency_hz, default: "4.0"}
  - arg: {name: sim_duration_s, default: "6.0"}
  - arg: {name: switch_at_s, default: "2.0"}
  - arg: {name: switch_frequency_hz, default: "3.0"}
  - arg: {name: table_path, default: ""}
  - arg: {name: objective, default: speed}
  - node:
      exec: quadruped_plant
      name: plant
      namespace: /quadruped
      on_exit: shutdown
      param:
        - {name: mode, value: lockstep}
        - {name: plant_rate_hz, value: 10000.0}
        - {name: publish_rate_hz, value: 100.0}
        - {name: command_rate_hz, value: 100.0}
        - {name: clock_rate_hz, value: 100.0}
        - {name: sim_duration_s, value: $(var sim_duration_s)}
        - {name: leg_variant, value: $(var legs)}
        - {name: leg_variant_source, value: upstream}
        - {name: leg_change_timeout_s, value: 0.5}
        - {name: lockstep.startup_min_ready, value: 2}
        - {name: settle_s, value: 0.5}
        - {name: initial_joint_commands_rad, value: [0.1, 0.1, -0.1, -0.1, 0.0, 0.0, 0.0, 0.0]}
  - node:
      exec: cpg_node
      name: cpg
      namespace: /quadruped
      param:
        - {name: rate_hz, value: 100.0}
        - {name: gait, value: trot}
        - {name: leg_variant, value: $(var legs)}
        - {name: table_i, value: true}
        - {name: cpg.frequency_hz, value: $(var frequency_hz)}
        - {name: switch.at_s, value: $(var switch_at_s)}
        - {name: switch.gait, value: trot}
        - {name: switch.frequency_hz, value: $(var switch_frequency_hz)}
  - node:
      exec: stiffness_scheduler_node
      name: stiffness_scheduler
      namespace: /quadruped
      param:
        - {name: profile, value: frequency}
        - {name: frequency.table_path, value: $(var table_path)}
        - {name: frequency.objective, value: $(var objective)}
        - {name: frequency.initial_variant, value: $(var legs)}
        - {name: frequency.settle_window_s, value: 0.3}
        - {name: frequency.settle_tolerance_hz, value: 0.01}
duration_s: 300.0
record:
  enabled: $(var record)
  topics: [/quadruped/state, /quadruped/joint_command, /quadruped/cpg_state, /quadruped/leg_variant_command, /quadruped/gait_command, /diagnostics]
  output: $(var bag_dir)
