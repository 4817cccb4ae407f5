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

# The executor log entry this status reports, so that a client reads it without parsing message.
# Empty event_kind: a state or availability change that is no log entry (IDLE, "sensors lost").
string event_kind        # start, action, stop, signature, branch, margin, unloaded, arrive, join,
                         # succeeded, failed, canceled, replan or replanned (sensed contact changes
                         # come at the sensor rate on /executor/contact_events instead)
int32 event_node -1      # plan node of the entry (for action: the node it leaves); -1: none
uint32 plan_index        # plan of the run the entry belongs to: 0, then k after the k-th replan
int32[] targets          # action: the nodes the primitive may reach
string action_type       # action: connect, guarded or slide
Configuration2D motion   # action: commanded displacement [m, m, rad], world frame
int32 chosen_child -1    # branch: the child chosen; -1 otherwise
string[] sensed          # signature, branch, margin: the sensed contacts, as sensor.side
