# State of the planar seed 002 quadruped plant (sim-plant quadruped) at t_k. SI units.
# Legs FL, FR, RL, RR; joints in command order: hips FL FR RL RR, then knee servos FL FR RL RR.
std_msgs/Header header
string leg_variant                        # S1 | S2 | S3 | custom

float64 body_x_m                          # forward position of the hip-line centre
float64 body_z_m                          # height of the hip line above the ground
float64 body_pitch_rad                    # nose up +
float64 body_vx_m_per_s
float64 body_vz_m_per_s
float64 body_pitch_rate_rad_per_s

float64[8] joint_position_rad             # servo output angles (knee: before the cable)
float64[8] joint_velocity_rad_per_s
float64[8] servo_torque_nm                # servo output torques over the last step
float64[4] crank_rad                      # four-bar crank angle (knee frame, after the cable)
float64[4] series_deflection_rad          # crank - knee input (series spring deflection)
bool[4] foot_contact
float64[4] foot_force_x_n                 # ground force on each foot, forward
float64[4] foot_force_z_n                 # ground force on each foot, up
float64 positive_servo_work_j             # integral of sum max(0, torque * speed) over the 8 servos (COT, sec. V-D)
