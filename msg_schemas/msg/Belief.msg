# A belief over the gripper configuration: a Gaussian summary and, optionally, particles.
#
# Three ways to describe it, in order of precedence:
#   1. particles non-empty: the particles are used as-is (particle_count is then ignored).
#   2. mean + covariance (any non-zero entry): sample particle_count particles.
#   3. mean + std (covariance all zero): sample particle_count particles with a diagonal
#      covariance diag(std.x^2, std.y^2, std.theta^2).
# An all-zero Belief (no particles, particle_count 0, zero mean, std and covariance) is "unset":
# in a ComputePlan request it means "use the scenario's start belief". A Belief that gives a mean,
# std or covariance needs particle_count >= 1; ComputePlan also refuses a std <= 0 on any axis
# and a covariance that is not symmetric positive definite (INVALID_REQUEST).

std_msgs/Header header

Configuration2D mean

# Row-major 3x3 covariance of (x, y, theta); units [m^2, m^2, rad^2] on the diagonal,
# [m^2], [m*rad] off the diagonal.
float64[9] covariance

# Per-axis standard deviation [m, m, rad]; used only when covariance is all zero.
Configuration2D std

# Number of particles to sample; used only when particles is empty.
uint32 particle_count

# Explicit particles; if non-empty they are used as-is.
Configuration2D[] particles
