# Parameters of the executor node (rcerrt_ros/nodes/executor_node.py; docs/ros-interface.md).
#   ros2 run rcerrt_ros executor --ros-args --params-file config/executor.yaml
# use_sim_time: gripper_sim publishes /clock (config/gripper_sim.yaml: publish_clock, real_time_factor
# 4); against a simulator or robot on the wall clock set it false.
executor:
  ros__parameters:
    use_sim_time: true          # run on gripper_sim's /clock (needed at a real_time_factor other than 1)
    scenario: grasp             # gripper (sensors, rotation radius): shipped name or YAML path
    control_rate: 100.0         # [Hz] executor updates (twists on /gripper/cmd_vel)
    on_threshold: 0.0           # [N] a sample above counts towards making contact; 0 = the scenario's
                                # planner.contact_force_threshold (what the planner predicts with)
    off_threshold: 0.5          # [N] a sample below counts towards losing contact
    debounce: 3                 # consecutive wrench samples for any contact change
    speed: 0.0                  # [m/s] commanded speed in the C-space metric; 0 = the scenario's
                                # planner.execution_speed (what the planner predicts forces with)
    settle_time: 0.05           # [s] wait after a motion stops before the signature is read
    engage_time: 0.1            # [s] a slide ignores contact losses this long after it starts (twice
                                # the in-process executor's: the reload comes through DDS and the debounce)
    engage_limit: 0.3           # [s] after engage_time, a start contact not yet sensed again is waited for
                                # this long after the slide's start before its loss counts
    hold_time: 0.03             # [s] a guarded/slide motion keeps its twist this long after its event,
                                # and stops only if the event still holds then
    timeout_factor: 2.0         # a primitive times out after factor x its nominal duration + margin
    timeout_margin: 2.0         # [s]
    sensor_timeout: 0.5         # [s, node clock] a sensor silent this long fails the run: STALE_SENSORS
    wall_sensor_timeout: 2.0    # [s, wall clock] the same on the wall clock (catches a stopped /clock)
    normal_tolerance: 0.6       # [rad] chosen branches whose normals differ more are logged as warnings
    accept_unloaded: false      # true: accept signatures lacking expected contacts of pads sensing nothing
    execute_latest_plan: false  # true: execute every plan received on /rcerrt/plan as it arrives
    replan_on_unexpected: false # true: every run replans on an event no branch matches (goals may ask too)
    max_replans: 3              # replans allowed in one run
    replan_time_budget: 20.0    # [s] planning time of one replan
    replan_max_iterations: 0    # planning iterations of one replan at most (0: no limit)
    replan_timeout: 10.0        # [s, wall clock] wait for the planner service, and for its answer beyond the budget
    replan_seed: 1              # seed of the replanning beliefs and of the planner seeds asked for
    planner_service: /rcerrt/make_plan  # the planner's ComputePlan service (replans; availability on /executor/status)
