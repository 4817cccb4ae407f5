# Parameters of the gripper_sim node (rcerrt_ros/nodes/gripper_sim_node.py; docs/ros-interface.md).
#   ros2 run rcerrt_ros gripper_sim --ros-args --params-file config/gripper_sim.yaml
gripper_sim:
  ros__parameters:
    scenario: grasp            # shipped name (grasp, corner, slot) or a scenario YAML path
    seed: 0                    # start draws (successive resets: successive draws) and sensor noise
    start_pose: []             # [x, y, theta] in world (floats); empty = draw from the scenario belief
    real_time_factor: 4.0      # simulated s per wall-clock s: an execution (2.5 to 3.5 min simulated) in < 1 min
    command_timeout: 0.5       # [s, simulated] zero the command when no twist arrives for this long
    wrench_rate: 200.0         # [Hz, simulated] fingertip wrenches, averaged over the 1 ms physics steps
    ground_truth_rate: 50.0    # [Hz, simulated] /gripper/ground_truth
    marker_rate: 10.0          # [Hz, simulated] /gripper/markers (RViz: gripper outline, pads by force); 0 = none
    pad_force_full_scale: 10.0 # [N] pad force drawn red; grey = unloaded, yellow = half of it
    publish_clock: true        # publish /clock (simulated time) and stamp with it; the other nodes run
                               # on it with use_sim_time: true (config/executor.yaml)
    clock_rate: 200.0          # [Hz, simulated] /clock, when published (executor timers tick on it)
    tick_period: 0.005         # [s, wall clock] period of the physics pacing timer
    lockstep: true             # with publish_clock: while twists keep coming (zero ones too), simulated
                               # time runs at most lockstep_lead past the latest twist (load-independent
                               # reaction times)
    lockstep_lead: 0.02        # [s, simulated] more than the executor's control period (0.01 s)
    lockstep_timeout: 1.0      # [s, wall clock] without a twist for this long, lockstep runs on
    physics: realistic         # preset (realistic, model, friction, stiff, rough) with optional
                               # ,key=value overrides (tracking, friction, noise [N], torque_noise [N m])
    bias: [0.0, 0.0, 0.0]      # sensor bias (fx [N], fy [N], tz [N m]), both sensors
    damping: 0.0               # [N s/m] damper tracking gain; 0 = the scenario's gripper.damping
