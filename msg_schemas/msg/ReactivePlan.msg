# A reactive plan: a tree of motion primitives whose branches are chosen at run time from
# sensed contact events.

std_msgs/Header header

string planner   # "cerrt" | "rcerrt"
string scenario  # name of the scenario the plan was made for

PlanNode[] nodes  # indexed by PlanNode.id
uint32 root       # id of the root node

PlanStatistics statistics

# Signatures also carry the travelled distance before the event (see ContactSignature.travel_bin).
bool proprioception
float64 travel_resolution  # [m] bin width of the travelled distance
