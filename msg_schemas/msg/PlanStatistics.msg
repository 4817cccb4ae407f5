# Statistics of one planner run.

uint32 iterations
uint32 tree_nodes
uint32 splits         # extensions whose particles split into sibling contact states
uint32 merges
uint32 branch_points  # branch points in the returned plan
float64 planning_time  # [s] wall-clock time
float64 predicted_success  # fraction of fresh start particles the plan brings into the goal in the
                           # planner's model (validation); NaN when not validated
uint32 repairs             # times the planner planned again because predicted_success was too low
float64 first_solution_time    # [s] wall-clock time to the first plan found, before its validation
                               # and repairs; NaN when none was found
uint32 first_solution_iterations  # iterations to the first plan found
