# Parameters of the planner node, written by `python -m rcerrt_ros.parameters --write`
# from rcerrt_ros/parameters/planner.py (docs/ros-interface.md).
#   ros2 run rcerrt_ros planner --ros-args --params-file config/planner.yaml
planner:
  ros__parameters:
    scenario: grasp             # default scenario: a shipped name (grasp, corner, slot) or a YAML
                                # path
    planner: rcerrt             # default planner, rcerrt or cerrt
    time_budget: 60.0           # [s] default planning time (a request's options.time_budget 0
                                # selects it), at most max_time_budget
    seed: 0                     # default seed (a request's options.seed 0 selects it)
    particle_count: 0           # default particle count; 0 = the scenario's
    max_time_budget: 600.0      # [s] largest time budget a request may ask for (larger:
                                # INVALID_REQUEST)
    max_particles: 2000         # largest particle count a request may ask for, sampled
                                # (start.particle_count, options.particle_count) or explicit
                                # (start.particles); larger: INVALID_REQUEST
    execute_action: /executor/execute_plan # the executor's ExecutePlan action, for execute: true
    execute_timeout: 5.0        # [s] wait for the executor's action server, and for its answer to
                                # each of up to three goal requests; an executing action goal fails
                                # when the executor is gone from the graph this long
    frame_id: world             # frame of published plans and markers; keep world, the fixed frame
                                # of gripper_sim and of config/rcerrt.rviz (the executor draws a
                                # plan in its header frame)
    publish_tree: false         # also draw the whole search tree in /rcerrt/markers
    workers: 1                  # racing planner instances in separate processes; the one that
                                # solves in the fewest iterations wins, so a seed still gives one
                                # plan
