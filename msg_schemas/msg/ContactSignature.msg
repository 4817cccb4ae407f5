# What the executor expects to sense on arriving at a plan node: the observable part of a
# contact state.

SensedContact[] contacts  # empty = no sensed contact

# Distance moved before the event [m]; used only when the plan uses proprioception, else NaN.
float64 travel

# 1 + the bin of the travelled distance (floor(travel / ReactivePlan.travel_resolution)) when the
# plan uses proprioception; 0 = not used.
uint32 travel_bin
