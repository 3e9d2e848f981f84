# Seed 002: the 400 g quadruped pronking (in place), CPG (100 Hz, Table I) + planar plant (10 kHz) in lockstep.
#   tendon launch launch-configs/quadruped_pronk.yaml [frequency_hz:=1|2|3|4] [legs:=S1|S2|S3] [sim_duration_s:=5.0]
#     [switch_at_s:=3 switch_gait:=trot] [coupling:=fast_switch]  (α_φ preset: "" = the paper's 1, fast_switch = 2.55)
# (inside a private network namespace: scripts/in-netns.sh). Pronking: d = 0.3, knees 1.5 rad retraction from -0.5 (Table I).
# Recorded into bags/quadruped_pronk_<UTC time>/ unless record:=false.
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: bag_dir, default: ../bags/}
  - arg: {name: legs, default: S1}
  - arg: {name: frequency_hz, default: "4.0"}
  - arg: {name: sim_duration_s, default: "5.0"}
  - arg: {name: gait, default: pronk}
  - arg: {name: switch_at_s, default: "-1.0"}
  - arg: {name: switch_gait, default: pronk}
  - arg: {name: switch_frequency_hz, default: "4.0"}
  - arg: {name: coupling, default: ""}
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
        - {name: settle_s, value: 0.5}
        - {name: initial_joint_commands_rad, value: [0.1, 0.1, -0.1, -0.1, -0.5, -0.5, -0.5, -0.5]}
  - node:
      exec: cpg_node
      name: cpg
      namespace: /quadruped
      param:
        - {name: rate_hz, value: 100.0}
        - {name: gait, value: $(var gait)}
        - {name: leg_variant, value: $(var legs)}
        - {name: table_i, value: true}
        - {name: cpg.frequency_hz, value: $(var frequency_hz)}
        - {name: switch.at_s, value: $(var switch_at_s)}
        - {name: switch.gait, value: $(var switch_gait)}
        - {name: switch.frequency_hz, value: $(var switch_frequency_hz)}
        - {name: coupling, value: $(var coupling)}
duration_s: 300.0
record:
  enabled: $(var record)
  topics: [/quadruped/state, /quadruped/joint_command, /quadruped/cpg_state, /diagnostics]
  output: $(var bag_dir)
