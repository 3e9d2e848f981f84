# A gait and/or CPG parameter change (targets p_d of seed 002 eq. 6; the CPG smooths toward
# them with alpha_p, so a change never jumps a phase). A field at its "keep" value leaves the
# current target alone. Applied in this order: Table I preset (if asked), then the fields.
std_msgs/Header header
string gait                               # pronk | trot | bound | pace | walk; "" = keep
bool use_table_i                          # load Table I's preset for (gait, frequency_hz, leg_variant) first
string leg_variant                        # S1 | S2 | S3 (Table I's trot o_r depends on it); "" = S1
float64 frequency_hz                      # f, Hz; < 0 = keep
float64 duty_factor                       # d in (0, 1); < 0 = keep
float64 knee_retraction_timing_fraction   # o_r in [0, 1]; < 0 = keep
bool set_joint_shape                      # true: the four arrays below replace a^h, o^h, a^k, o^k
float64[4] hip_amplitude_rad              # a^h_i, FL FR RL RR
float64[4] hip_offset_rad                 # o^h_i
float64[4] knee_amplitude_rad             # a^k_i
float64[4] knee_offset_rad                # o^k_i
