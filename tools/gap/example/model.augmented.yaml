# sim-plant/models/sea_bench.yaml with the effects found by `tendon gap` on lab_run.csv
name: sea_bench_augmented
description: seed 003 eq. (1), output clamped; nominal (no effects)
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
  bag:
    topic: /sea/command
    field: motor_command_v
outputs:
- name: x1
  column: x1
  unit: m
  bag:
    topic: /sea/state
    field: motor_position_m
- name: f_a
  column: f_a
  unit: N
  bag:
    topic: /sea/state
    field: force_n
effects:
- effect: time_delay
  acts_on: u
  params:
    delay_s: 0.004001587270265646
- effect: stiction
  acts_on: x1
  params:
    coulomb_n: 12.00094427239074
    smoothing_velocity_m_per_s: 0.0010057208074377537
    static_n: 24.011787800136915
    stribeck_velocity_m_per_s: 0.019988630734937535
