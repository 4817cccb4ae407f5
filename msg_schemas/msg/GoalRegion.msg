# A goal region: an axis-aligned box in C-space (world frame).
# A GoalRegion whose min and max are both all zero is "unset": in a ComputePlan request it
# means "use the scenario's goal".

Configuration2D min  # [m, m, rad]
Configuration2D max  # [m, m, rad]

# Required fraction of particles inside the box, in (0, 1]; 0 = the scenario's default.
float64 fraction
