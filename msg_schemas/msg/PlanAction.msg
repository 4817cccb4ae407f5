# A motion primitive of a reactive plan.

uint8 CONNECT=1  # move the commanded displacement
uint8 GUARDED=2  # move along the direction until the expected contact event (at most max_length)
uint8 SLIDE=3    # move while keeping contact until the contact changes (at most max_length)

uint8 type

# Commanded C-space displacement in the world frame [m, m, rad]; for GUARDED and SLIDE the
# direction scaled by the maximum length.
Configuration2D motion

float64 max_length  # [m or rad-equivalent] C-space length limit of the motion
float64 speed       # [m/s] commanded speed along the motion
