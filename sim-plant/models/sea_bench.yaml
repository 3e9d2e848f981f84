# SEA bench, seed 003 eq. (1) with the output clamped (x3 = 0):
#   M x1'' = k_m u − d x1' − c_tot x1,   f_a = c_tot x1,   c_tot = c_b c_s / (c_b + c_s)
# M = 14 kg, c_b = 80 kN/m, c_s = 70.6 kN/m (the two pretensioned 35.3 kN/m springs of Table 1 in
# parallel), d = 680 N s/m, k_m = 60 N/V. Integrated by sim_plant::sea::SeaPlant (RK4).
# Signals: time [s], u [V] commanded (zero-order hold), x1 [m] and f_a [N] measured outputs.
name: sea_bench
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
effects: []
