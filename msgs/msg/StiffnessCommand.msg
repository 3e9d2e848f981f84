# Desired impedance of one compliant joint: K*, B* and set-point x2* (seed 001 eqs. 6-9),
# reached over ramp_time_s. Translational at the leg attachment (x2 = theta2 * r2).
std_msgs/Header header
string joint

float64 stiffness_n_per_m      # K*, desired stiffness; must be finite and > 0
float64 damping_n_s_per_m      # B*, desired damping; must be finite and >= 0
float64 setpoint_m             # x2*, equilibrium position
float64 ramp_time_s            # time to move from the current to the new values; 0 = step
