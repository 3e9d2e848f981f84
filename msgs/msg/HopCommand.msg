# Desired gait of the Raibert hopper (issue 6): forward speed and apex height. Any publisher (rclpy,
# tendon topic pub); applies from the first controller tick after it arrives. A non-finite value or an
# apex height not above the leg length is refused with a logged reason.
std_msgs/Header header

float64 forward_speed_m_per_s             # v*, m/s (0 = hop in place)
float64 apex_height_m                     # desired apex height of the hip (body), m
