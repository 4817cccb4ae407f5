# State of the plan executor.
# SUCCEEDED, FAILED and CANCELED are terminal: a run that reached one of them publishes no other
# state after it (a new run starts with EXECUTING). A plan that stops on a contact event no branch
# matches while replanning is allowed publishes REPLANNING (the event in message), not FAILED.

string IDLE="IDLE"
string EXECUTING="EXECUTING"
string REPLANNING="REPLANNING"  # stopped (zero twist), waiting for the planner's new plan
string SUCCEEDED="SUCCEEDED"
string FAILED="FAILED"
string CANCELED="CANCELED"

std_msgs/Header header

string state  # one of the constants above

uint32 current_node  # id of the plan node being executed towards
string message       # human-readable detail, e.g. the branch taken
