# Desired gait of the Raibert hopper (issue 6): forward speed and apex height. Any publisher (rclpy,
# tendon topic pub); applies at the first controller tick at or after header.stamp (a zero or past
# stamp = the next tick), so a command sent ahead of its stamp lands on the same tick in every run. A
# non-finite value or an apex height not above the leg length is refused with a logged reason.
std_msgs/Header header

float64 forward_speed_m_per_s             # v*, m/s (0 = hop in place)
float64 apex_height_m                     # desired apex height of the hip (body), m
