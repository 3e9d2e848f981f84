# Command from the AMASC set-point controller to the plant (or the real amplifiers).
# header.stamp is the t_k of the AmascState this command answers (lockstep contract).
std_msgs/Header header
string joint

float64 motor_torque_n_m              # tau1 = r1 F_com, eq. (9)
float64 pretension_command_m          # x3*, pretension actuator position target (inside the mechanism range)
float64 pretension_force_n            # F3, pretension motor force: PID + holding feed-forward (sec. 3.2)
