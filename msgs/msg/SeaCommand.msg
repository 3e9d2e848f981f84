# Motor command from the SEA controller to the plant (or the real amplifier).
# header.stamp is the t_k of the SeaState this command answers (lockstep contract).
std_msgs/Header header
string joint

float64 motor_command_v       # u, the control command (V); F_m = k_m * u in the ideal model
float64 force_reference_n     # F_ref the controller was tracking when it produced u
float64 spring_length_reference_m  # l_ref = F_ref / c_s (seed 003 §4.3.2)
