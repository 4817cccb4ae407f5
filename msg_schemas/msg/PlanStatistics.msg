# Statistics of one planner run.

uint32 iterations
uint32 tree_nodes
uint32 splits         # extensions whose particles split into sibling contact states
uint32 merges
uint32 branch_points  # branch points in the returned plan
float64 planning_time  # [s] wall-clock time
