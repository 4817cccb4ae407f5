# Parameters of the gripper_sim node, written by `python -m rcerrt_ros.parameters --write`
# from rcerrt_ros/parameters/gripper_sim.py (docs/ros-interface.md).
#   ros2 run rcerrt_ros gripper_sim --ros-args --params-file config/gripper_sim.yaml
gripper_sim:
  ros__parameters:
    scenario: grasp             # shipped scenario name (grasp, corner, slot) or a scenario YAML
                                # path
    seed: 0                     # seed of the start draws (successive resets: successive draws)
                                # and, through a spawned stream, of the sensor noise
    start_pose: []              # [m, m, rad] explicit start [x, y, theta] in world (floats); empty
                                # = draw from the belief; setting it teleports the gripper there
    real_time_factor: 4.0       # simulated seconds per wall-clock second. Set here: an execution
                                # (2.5 to 3.5 min simulated) in under a minute (node default 1.0)
    command_timeout: 0.5        # [s, simulated] zero the command when no twist arrived for this
                                # long
    wrench_rate: 200.0          # [Hz, simulated] fingertip wrench messages, averaged over the 1 ms
                                # physics steps and rounded to whole steps
    ground_truth_rate: 50.0     # [Hz, simulated] /gripper/ground_truth messages
    marker_rate: 10.0           # [Hz, simulated] /gripper/markers (gripper outline, pads by
                                # force); 0 = none
    pad_force_full_scale: 10.0  # [N] pad force drawn red in /gripper/markers (the magnitude of the
                                # pad's latest wrench force; 0 N grey, half of it yellow)
    publish_clock: true         # publish /clock with the simulated time and stamp every message
                                # with it; the other nodes then run on it with use_sim_time. Set
                                # here: the launched nodes run on simulated time
                                # (config/executor.yaml) (node default false)
    clock_rate: 200.0           # [Hz, simulated] /clock messages, when published (the executor
                                # timers tick on it)
    tick_period: 0.005          # [s, wall clock] period of the physics pacing timer (each tick
                                # takes the physics steps owed)
    lockstep: true              # with publish_clock: while twists keep coming (zero ones too),
                                # simulated time runs at most lockstep_lead past the arrival of the
                                # latest twist, so that the commanding node's clock and reaction
                                # time in simulated time stay bounded however loaded the machine
                                # is. Set here: load-independent reaction times of the executor
                                # (node default false)
    lockstep_lead: 0.02         # [s, simulated] see lockstep; more than the executor's control
                                # period (0.01 s)
    lockstep_timeout: 1.0       # [s, wall clock] lockstep waits this long for the next twist, then
                                # runs on (with a warning if the last twist was nonzero;
                                # command_timeout then applies)
    physics: realistic          # how the simulator behaves: a preset (realistic, model, friction,
                                # stiff, rough) with optional ,key=value overrides of tracking,
                                # friction, noise [N] and torque_noise [N m], e.g.
                                # rough,friction=0.4
    bias: [0.0, 0.0, 0.0]       # sensor bias (fx [N], fy [N], tz [N m]), the same on every sensor
    damping: 0.0                # [N s/m] translational damping of the damper tracking; 0 = the
                                # scenario's gripper.damping, which the planner's model uses
