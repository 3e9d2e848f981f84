# Set-point controller status for one AMASC joint at t_k (seed 001 eqs. 6-9).
std_msgs/Header header
string joint

string emulation_status               # tuned | adjusting | emulating
bool emulating                        # K* outside the mechanism's range: the motor emulates the rest (eq. 7)
float64 requested_stiffness_n_per_m   # K* asked (before sanitising)
float64 applied_stiffness_n_per_m     # K* used after sanitising
float64 achievable_stiffness_n_per_m  # nearest stiffness the springs can give (= K_eff when not emulating)
float64 k_eff_n_per_m                 # K_eff(x3) of the law's model
float64 motor_position_target_m       # x1*, eq. (7)
float64 motor_velocity_target_m_per_s # dx1*/dt, eq. (8)
float64 motor_force_n                 # F_com, eq. (9), after saturation
float64 spring_force_estimate_n       # eq. (11) F_eff used for cancellation
bool saturated                        # F_com hit the motor force limit
string corrections                    # command fields changed before use, with reasons ("" = none)
