# What the stiffness scheduler schedules for one AMASC joint at t_k, and what is physically achieved.
# header.stamp is the t_k of the AmascState it answers (chained lockstep: scheduler -> set-point law).
std_msgs/Header header
string joint

float64 stiffness_n_per_m             # K*(t) handed to the set-point law (not clamped: out of range is emulated, eq. 7)
float64 damping_n_s_per_m             # b*(t) = B*/r2^2, total desired leg damping
float64 setpoint_m                    # x2*(t)
float64 setpoint_velocity_m_per_s     # dx2*/dt of the ramp
float64 pretension_target_m           # x3* for this step: rate limited, inside the range
float64 pretension_goal_m             # inversion K_eff^-1(K*) before the rate limit
float64 requested_stiffness_n_per_m   # K* of the last accepted StiffnessCommand
float64 scheduled_stiffness_n_per_m   # model K_eff(x3*)
float64 achieved_stiffness_n_per_m    # model K_eff(x3 measured)
bool settled                          # ramp done and x3* at the goal
bool clamped                          # K* outside [K_min, K_max]: the set-point law emulates the rest
string schedule_status                # in_range | clamped_low | clamped_high
string profile                        # scheduler profile in use (direct, ...)
