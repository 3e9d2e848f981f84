# The gap workflow through the stack (issue 8): the seed 003 SEA bench, open loop (u = a 0.1–20 Hz
# multisine in V, seed 003 §4.1), with a hidden effect in the plant: plant_simulator's `model_file`
# is a gap model with `effects:` (default: Stribeck friction F_S 24 N / F_C 12 N, see
# sim-plant/models/sea_bench_hidden_stiction.yaml). Lockstep, recorded; then
#   tendon gap --model sim-plant/models/sea_bench.yaml --measured <bag> --out gap/
# names the effect, and this same file with model_file:=gap/model.augmented.yaml (absolute path)
# re-runs the plant with the augmented model on the same excitation (tests/tests/gap_stack.rs).
# model_file:=sim-plant/models/sea_bench.yaml is the clean robot (no hidden effect). Relative
# model paths resolve against the repository root. Inside a private network namespace:
#   scripts/in-netns.sh target/release/tendon launch launch-configs/sea_gap_measured.yaml
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: bag_dir, default: ../bags/}
  - arg: {name: sim_duration_s, default: "15.0"}
  - arg: {name: model_file, default: sim-plant/models/sea_bench_hidden_stiction.yaml}
  - arg: {name: effects, default: ""}                     # extra effects, YAML list text (appended)
  - arg: {name: excitation_rms, default: "1.5"}           # V
  - arg: {name: f_min_hz, default: "0.1"}
  - arg: {name: f_max_hz, default: "20.0"}
  - arg: {name: period_s, default: "10.0"}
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
        - {name: model_file, value: $(var model_file)}
        - {name: effects, value: $(var effects)}
        - {name: lockstep.safe_command, value: hold_last}
  - node:
      exec: sea_impedance_node
      name: sea_controller
      namespace: /sea
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: mode, value: open_loop}
        - {name: excitation.kind, value: multisine}
        - {name: excitation.target, value: motor_command}
        - {name: excitation.rms, value: $(var excitation_rms)}
        - {name: excitation.f_min_hz, value: $(var f_min_hz)}
        - {name: excitation.f_max_hz, value: $(var f_max_hz)}
        - {name: excitation.period_s, value: $(var period_s)}
duration_s: 120.0
record:
  enabled: $(var record)
  topics: [/sea/state, /sea/command]
  output: $(var bag_dir)
