# State of the planar one-legged hopper (sim-plant hopper, issue 6; seed 001 §2, §4.3) at t_k. SI units.
# header.stamp is the simulation time t_k this state belongs to (lockstep contract).
# x forward, z up; pitch nose-up positive; leg angle from the downward vertical, + = foot ahead.
std_msgs/Header header
string knee                               # amasc | ideal

float64 body_x_m                          # hip (= body centre of mass) position
float64 body_z_m
float64 body_vx_m_per_s
float64 body_vz_m_per_s
float64 body_pitch_rad
float64 body_pitch_rate_rad_per_s
float64 foot_x_m
float64 foot_z_m
float64 foot_vx_m_per_s
float64 foot_vz_m_per_s
float64 com_x_m                           # whole-robot centre of mass (body + foot)
float64 com_z_m
float64 com_vx_m_per_s
float64 com_vz_m_per_s

float64 leg_length_m                      # l
float64 leg_extension_m                   # e = l - l0 (the AMASC x2)
float64 leg_extension_rate_m_per_s        # de/dt
float64 leg_angle_rad                     # phi
float64 leg_angle_rate_rad_per_s
float64 leg_axial_force_n                 # knee force along the leg pushing the foot out (spring + leg damping)
float64 knee_deflection_m                 # AMASC dx = e - x1 (ideal: e - s)
float64 knee_setpoint_m                   # AMASC x1 = theta1 r1 (ideal: s)
float64 knee_stiffness_n_per_m            # AMASC K_eff(x3, 0) small-signal (ideal: k)
float64 knee_spring_force_n               # spring force along the leg, + = compressed (AMASC -F_eff(x3, dx); ideal -k dx)
float64 knee_tangent_stiffness_n_per_m    # dF/d(dx) at the present deflection (AMASC K_eff(x3, dx); ideal k)
float64 knee_spring_energy_j              # spring energy relative to dx = 0 (AMASC U(x3+dx) + U(x3-dx) - 2 U(x3))

float64 motor_angle_rad                   # AMASC theta1 (0 for the ideal knee)
float64 motor_velocity_rad_per_s
float64 pretension_m                      # AMASC x3 (0 for the ideal knee)
float64 pretension_velocity_m_per_s

bool in_contact                           # foot on the ground
float64 foot_normal_force_n               # ground normal force (load cell), 0 in flight
float64 foot_tangential_force_n
float64 foot_penetration_m                # below the ground surface, 0 in flight
float64 foot_penetration_rate_m_per_s     # d(penetration)/dt in contact, 0 in flight
float64 ground_stiffness_n_per_m          # true k_g of the segment under the foot (logging only; controllers estimate it)
uint64 touchdowns
uint64 liftoffs

float64 mechanical_energy_j               # kinetic + potential + knee spring + ground spring
float64 actuator_work_j                   # net work of hip, knee motor, pretension drive and ideal-knee jumps since t = 0
float64 actuator_positive_work_j          # integral of the positive part of that power since t = 0 (cost of transport)
