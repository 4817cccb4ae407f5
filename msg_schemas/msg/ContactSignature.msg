# What the executor expects to sense on arriving at a plan node: the observable part of a
# contact state.

SensedContact[] contacts  # empty = no sensed contact

# Distance moved before the event [m]; used only when the plan uses proprioception, else NaN.
float64 travel
