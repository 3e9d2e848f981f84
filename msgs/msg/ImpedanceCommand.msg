# Interaction mode of one SEA joint (seed 003 §2.2): robot in charge (stiffness) or patient in
# charge (zero_force), or plain force tracking / open loop. header.stamp: the command applies from
# the first controller tick with t_k >= stamp (a zero stamp = at once); in lockstep that makes a
# switch land on an exact tick.
std_msgs/Header header
string joint

string mode                    # force | stiffness | zero_force | open_loop; any other name is refused
float64 stiffness_n_per_m      # K_d rendered at the output (stiffness mode), N/m; clamped to [0, max]
float64 damping_n_s_per_m      # B_d rendered at the output (stiffness mode), N s/m; clamped to [0, max]
float64 rest_position_m        # x3_0, the rendered spring's rest position, m
