# Parameters of the executor node, written by `python -m rcerrt_ros.parameters --write`
# from rcerrt_ros/parameters/executor.py (docs/ros-interface.md).
#   ros2 run rcerrt_ros executor --ros-args --params-file config/executor.yaml
# use_sim_time: gripper_sim publishes /clock (config/gripper_sim.yaml: publish_clock,
# real_time_factor 4); against a simulator or robot on the wall clock set it false.
executor:
  ros__parameters:
    use_sim_time: true          # run on gripper_sim's /clock (needed at a real_time_factor other
                                # than 1)
    scenario: grasp             # the gripper executed (sensors, rotation radius): a shipped name
                                # or a YAML path; a plan made for another scenario name is refused
                                # (INVALID_PLAN)
    control_rate: 100.0         # [Hz] executor updates and twists on /gripper/cmd_vel
    on_threshold: 0.0           # [N] a wrench sample above counts towards making contact; 0 = the
                                # scenario's planner.contact_force_threshold, which the planner
                                # predicts contacts with
    off_threshold: 0.5          # [N] a sample below counts towards losing contact (hysteresis, at
                                # most on_threshold)
    debounce: 3                 # consecutive wrench samples for any contact change
    speed: 0.0                  # [m/s] commanded speed in the C-space metric; 0 = the scenario's
                                # planner.execution_speed, with which the planner predicts contact
                                # forces
    settle_time: 0.05           # [s] wait after a motion stops before the signature is read
    engage_time: 0.1            # [s] a slide ignores contact losses this long after it starts
    engage_limit: 0.3           # [s] after engage_time, the loss of a start contact not yet sensed
                                # again since the slide started does not end it until this long
                                # after its start; a contact sensed again counts from then on
    hold_time: 0.03             # [s] a guarded or slide motion keeps its twist this long after its
                                # terminating contact event, and stops only if the event still
                                # holds then
    timeout_factor: 2.0         # a primitive times out (TIMEOUT) after this times its nominal
                                # duration plus timeout_margin
    timeout_margin: 2.0         # [s] see timeout_factor
    sensor_timeout: 0.5         # [s, node clock] a sensor without a valid wrench this long fails
                                # the run with STALE_SENSORS (under use_sim_time simulated time,
                                # which pauses with the simulator)
    wall_sensor_timeout: 2.0    # [s, wall clock] the same on the wall clock, at least
                                # sensor_timeout: notices a stopped /clock or a dead simulator
    normal_tolerance: 0.6       # [rad] a chosen branch whose sensed normals differ more is logged
                                # as a warning
    accept_unloaded: false      # also accept a signature that lacks expected contacts of pads
                                # sensing nothing at all (exact matches preferred)
    pressed_margin: 0.3         # [m] a connect stops as blocked (NO_MATCHING_BRANCH, replanned
                                # where replanning is on) once its pads are sensed in contact for
                                # longer than the plan's pressed_travel plus this much commanded
                                # travel
    execute_latest_plan: false  # execute every plan received on /rcerrt/plan as it arrives (not
                                # the answers to replans)
    replan_on_unexpected: false # replan in every run on an event that matches no branch (a goal
                                # may also ask with its replan_on_unexpected); read when a run
                                # starts
    max_replans: 3              # replans allowed in one run
    max_fallbacks: 1            # replans allowed in one run from a guessed belief (no particle of
                                # the plan explained the event); a further unexplained event then
                                # fails the run with REPLAN_FAILED
    replan_time_budget: 20.0    # [s] planning time asked for per replan
    replan_max_iterations: 0    # planning iterations asked for per replan at most, whichever
                                # budget ends first (0: no limit); within it the answer does not
                                # depend on the planner's load
    replan_timeout: 10.0        # [s, wall clock] how long to wait for the planner service to
                                # appear, and for its answer beyond replan_time_budget
    replan_seed: 1              # seed of the replanning beliefs and of the planner seeds asked for
                                # (reproducible replans)
    planner_service: /rcerrt/make_plan # the planner's ComputePlan service, asked for replans; its
                                       # availability goes to /executor/status
