# The outcome of executing a plan: the fields of the ExecutePlan action's result, carried by the
# ComputePlan action's result when its goal sets execute.

bool success
uint16 error_code  # one of the ExecutePlan result constants (rcerrt_msgs/action/ExecutePlan); 0 = none
string error_msg   # human-readable reason, empty on success

uint32[] visited_nodes    # ids of the plan nodes reached, in order
string[] branches_taken   # e.g. "node 4 -> 7 on left_fingertip.tip (0.00, 1.00)"
