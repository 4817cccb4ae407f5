# Parameters of the planner node:
#   ros2 run rcerrt_ros planner --ros-args --params-file config/planner.yaml
planner:
  ros__parameters:
    scenario: grasp            # shipped scenario name (grasp, corner, slot) or a YAML path
    planner: rcerrt            # default planner: rcerrt or cerrt
    time_budget: 60.0          # [s] default planning time
    seed: 1                    # default random seed (a request's options.seed = 0 selects it)
    particle_count: 0          # default particle count; 0 = the scenario's
    max_time_budget: 600.0     # [s] largest time budget a request may ask for (larger: INVALID_REQUEST)
    max_particles: 2000        # largest particle count a request may ask for, sampled or explicit
    execute_action: /executor/execute_plan
    execute_timeout: 5.0       # [s] wait for the executor, and for its answer to each goal request
    frame_id: world            # frame of /rcerrt/plan and /rcerrt/markers (the one fixed frame of all nodes)
    publish_tree: false        # true: /rcerrt/markers also draws the whole search tree
    workers: 1                 # racing planner instances (processes); the fewest iterations wins. 2 on a 2-core machine
