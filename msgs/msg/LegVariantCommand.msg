# Which leg variant (seed 002 §V-A: S1, S2, S3) the quadruped plant should wear: the output of the
# stiffness scheduler's `frequency` profile. The plant swaps a leg's springs while that leg is in the
# air (as a variable-stiffness leg changes stiffness in swing), each leg at its own safe moment.
# Chained lockstep: one per tick, stamped the t_k it answers (the plant waits for it when its
# `leg_variant_source` is `upstream`).
std_msgs/Header header
string leg_variant                # S1 | S2 | S3
float64 frequency_hz              # gait frequency the choice was made for, Hz (NaN before any)
float64 predicted_speed_m_per_s   # the sweep table's interpolated speed of this variant at that f, m/s
