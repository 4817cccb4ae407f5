# State of the plan executor.

string IDLE="IDLE"
string EXECUTING="EXECUTING"
string SUCCEEDED="SUCCEEDED"
string FAILED="FAILED"
string CANCELED="CANCELED"

std_msgs/Header header

string state  # one of the constants above

uint32 current_node  # id of the plan node being executed towards
string message       # human-readable detail, e.g. the branch taken
