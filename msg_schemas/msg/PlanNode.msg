# One node of a reactive plan tree.

uint32 id
int32 parent  # id of the parent node, -1 for the root

PlanAction action  # the action leading into this node (unused for the root)

# Belief summary at this node.
Configuration2D mean
float64[9] covariance  # row-major 3x3 of (x, y, theta) [m^2, rad^2]
uint32 particle_count
Configuration2D[] particles  # the belief's particles (lossless plans; may be empty in summaries)

ContactState contact_state
ContactSignature expected_signature  # what the executor should sense on arrival

uint32[] children  # ids of the child nodes

bool is_branch_point  # its children are siblings told apart by their contact signatures
bool is_sibling       # one of several outcomes of the same action from the parent
bool is_goal          # the belief at this node satisfies the goal region

# After arriving at this node, execution continues at node `join`; 0 = none (the root is never a
# join target). Ends the merge branch of a secondary sibling, which rejoins the primary there.
uint32 join

# The longest a pad pressed on the world during the incoming action in the planner's model, among
# the validation's particles that succeed [m, C-space metric: translation plus rotation_radius
# times rotation]. NaN: the plan was not validated. The executor stops a connect whose pads are
# sensed in contact for longer than this plus its pressed_margin parameter.
float64 pressed_travel
