# State of the AMASC knee, seed 001 Fig. 4(a) with Table 1 notation. SI units.
# Cable coordinates: x1 = theta1 * r1 (motor), x2 = theta2 * r2 (leg), dx = x2 - x1.
# header.stamp is the simulation time t_k this state belongs to (lockstep contract).
std_msgs/Header header
string joint

float64 motor_angle_rad               # theta1
float64 motor_velocity_rad_per_s      # dtheta1/dt
float64 leg_angle_rad                 # theta2
float64 leg_velocity_rad_per_s        # dtheta2/dt
float64 motor_position_m              # x1 = theta1 r1
float64 motor_velocity_m_per_s        # dx1/dt
float64 leg_position_m                # x2 = theta2 r2
float64 leg_velocity_m_per_s          # dx2/dt
float64 pretension_m                  # x3, spring pretension
float64 pretension_velocity_m_per_s   # dx3/dt over the last step
float64 deflection_m                  # dx = x2 - x1
float64 spring_force_n                # F_eff(x3, dx) = F_z(x3+dx) - F_z(x3-dx), eq. (1), true plant springs
float64 spring_stiffness_n_per_m      # dF_eff/d(dx) at (x3, dx), true plant springs (tangent)
float64 small_signal_stiffness_n_per_m # dF_eff/d(dx) at (x3, 0): the K_eff the springs give for small motions
float64 pretension_holding_force_n    # F_z(x3+dx) + F_z(x3-dx), force the pretension actuator holds (sec. 3.2)
float64 motor_torque_n_m              # tau1 applied over the last step (0 when the motor angle is imposed)
float64 external_torque_n_m           # tau_ext on the leg over the last step
float64 pretension_command_m          # x3* the plant applied over the last step
