# The "measured robot" of the gap workflow's stack test (issue 8, launch-configs/sea_gap_measured.yaml):
# the SEA bench of sea_bench.yaml with one hidden effect, Stribeck friction on the motor side
# (F_S = 24 N breakaway, F_C = 12 N Coulomb, v_s = 20 mm/s), simulated by plant_simulator's
# `model_file` (sim_plant::effects::SeaBench). `tendon gap` is run with the nominal sea_bench.yaml
# and must name it.
name: sea_bench_hidden_stiction
description: seed 003 eq. (1), output clamped; hidden Stribeck friction on x1 (truth for the gap stack test)
plant:
  sea:
    mass_kg: 14.0
    cable_stiffness_n_per_m: 80000.0
    spring_stiffness_n_per_m: 70600.0
    damping_n_s_per_m: 680.0
    motor_gain_n_per_v: 60.0
    friction_smoothing_velocity_m_per_s: 0.002
    max_substep_s: 0.001
inputs:
  - name: u
    column: u
    unit: V
    interpolation: zoh
    bag: {topic: /sea/command, field: motor_command_v}
outputs:
  - name: x1
    column: x1
    unit: m
    bag: {topic: /sea/state, field: motor_position_m}
  - name: f_a
    column: f_a
    unit: N
    bag: {topic: /sea/state, field: force_n}
effects:
  - effect: stiction
    acts_on: x1
    params: {static_n: 24.0, coulomb_n: 12.0, stribeck_velocity_m_per_s: 0.02}

