# Output of the seed 002 CPG (eqs. 1-6) at one tick: phases, the smoothed parameters p of
# eq. (6) in force, and the 8 joint commands it sent. Legs in the paper's order FL, FR, RL, RR.
# header.stamp is the t_k the commands answer (lockstep) or the CPG's clock time.
std_msgs/Header header
string gait                               # target gait: pronk | trot | bound | pace | walk

float64[4] phases_rad                     # phi_i, wrapped into [0, 2 pi)
bool[4] stance                            # phi_i < 2 pi d (first branch of eq. 3)
float64[4] phase_offsets_rad              # smoothed theta_i; psi_ij = theta_j - theta_i
float64 frequency_hz                      # smoothed f
float64 duty_factor                       # smoothed d
float64 knee_retraction_timing_fraction   # smoothed o_r
float64[8] joint_commands_rad             # hips FL FR RL RR (+ forward), knee servos FL FR RL RR (+ retract)
