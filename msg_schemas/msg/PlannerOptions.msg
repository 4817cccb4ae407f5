# Options of one planner run. The zero value of every field means "the node's default" (for
# max_iterations: no iteration limit), so that an all-zero PlannerOptions (as in an empty request
# "{}") plans with the node's defaults.

int64 SEED_DEFAULT=0  # seed value that selects the node's default seed

string planner         # "cerrt" | "rcerrt"; empty = the node's default
float64 time_budget    # [s]; 0 = the node's default
int64 seed             # random seed; SEED_DEFAULT (0) = the node's default
float64 gamma          # uncertainty weight and action probability, in (0, 1]; 0 = the node's default
uint32 particle_count  # 0 = the node's default
float64 min_success    # predicted success in (0, 1] below which the planner repairs the plan while
                       # its budget lasts; 0 = the scenario's (planner.min_success, 0.95)
uint32 max_iterations  # extension attempts, repairs included, after which planning stops as at the
                       # end of time_budget (whichever comes first); 0 = no limit. A seeded plan
                       # found within it is the same on any machine and under any load
