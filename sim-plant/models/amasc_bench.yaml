# AMASC bench, seed 001 rotational model with the motor position imposed and the leg free:
#   J2 θ2'' = −r2 F_eff(x3, r2 θ2 − r1 θ1) − B2 θ2'
# F_eff from eq. (1), F_z(z) = F_y(G(z)) G'(z) from eqs. (3)–(5) with the log-spiral pulleys of
# Table 2, linear fiberglass F_y(y) = a1 y, a1 = 3000 N/m, F_z(z) = 0 for z <= 0 (slack cable);
# J2 = 0.085 kg m², B2 = 0.38 N m s/rad, r1 = 0.00474 m, r2 = 0.1 m.
# Integrated by sim_plant::amasc::AmascPlant in Bench mode (RK4).
# Signals: time [s], theta1 [rad] and x3 [m] measured inputs (linear interpolation), theta2 [rad] output.
name: amasc_bench
description: seed 001 bench (motor position imposed, leg free); nominal (no effects)
plant:
  amasc:
    leg_inertia_kg_m2: 0.085
    leg_damping_n_m_s_per_rad: 0.38
    motor_radius_m: 0.00474
    leg_radius_m: 0.1
    fiberglass_rate_n_per_m: 3000.0
    friction_smoothing_velocity_m_per_s: 0.001
    max_substep_s: 0.001
inputs:
  - name: theta1
    column: theta1
    unit: rad
    interpolation: linear
    bag: {topic: /amasc/state, field: motor_angle_rad}
  - name: x3
    column: x3
    unit: m
    interpolation: linear
    bag: {topic: /amasc/state, field: pretension_m}
outputs:
  - name: theta2
    column: theta2
    unit: rad
    bag: {topic: /amasc/state, field: leg_angle_rad}
effects: []
