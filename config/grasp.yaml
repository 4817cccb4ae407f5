# The paper's 2D grasp (Fig. 1) with the geometry of the CERRT authors' 3-DOF gripper scene.
# Units: metres and radians. Schema: docs/scenarios.md.
name: grasp
description: >
  Move the planar gripper (x, y, theta) from above so that the object resting on the floor ends up
  between its fingers, under large uncertainty in the initial orientation.

world:
  # Configuration-space bounds for sampling (the free room); walls are 0.1 thick.
  bounds: {min: [-1.45, -2.50], max: [1.45, 0.34]}
  bodies:
    - name: ceiling
      box: {center: [0.0, 0.39], size: [3.1, 0.1]}
      surfaces: {bottom: ceiling}
    - name: floor
      box: {center: [0.0, -2.55], size: [3.1, 0.1]}
      surfaces: {top: floor}
    - name: west_wall
      box: {center: [-1.50, -1.105], size: [0.1, 3.09]}
      surfaces: {right: west_wall}
    - name: east_wall
      box: {center: [1.50, -1.105], size: [0.1, 3.09]}
      surfaces: {left: east_wall}
    - name: object
      # 0.343 wide, 0.39 tall: x in [-0.1685, 0.1745], y in [-2.516, -2.126] (rests on the floor).
      box: {center: [0.003, -2.321], size: [0.343, 0.39]}

gripper:
  # In the gripper frame: palm centre at the origin, fingers pointing to -y.
  parts:
    - {name: palm, role: palm, box: {center: [0.0, 0.0], size: [0.5, 0.5]}}
    - {name: left_finger, role: finger, box: {center: [-0.370, -0.296], size: [0.246, 0.759]}}
    - {name: right_finger, role: finger, box: {center: [0.368, -0.290], size: [0.246, 0.759]}}
  sensors:
    - name: left_fingertip
      attached_to: left_finger
      box: {center: [-0.370, -0.711], size: [0.133, 0.092]}
      sides: {tip: [0, -1], outer: [-1, 0], inner: [1, 0]}   # outward normal of each sensing face
    - name: right_fingertip
      attached_to: right_finger
      box: {center: [0.371, -0.688], size: [0.133, 0.092]}
      sides: {tip: [0, -1], outer: [1, 0], inner: [-1, 0]}
  max_force: 20.0    # [N] bound of the force tracking the commanded twist (simulator)
  max_torque: 2.0    # [N m] bound of the torque
  damping: 80.0      # [N s/m] gain of the twist tracking (rotation: times 0.5^2); sets the contact forces

start:
  mean: [0.0, -0.55, 0.0]     # every orientation fits here: the farthest gripper point is 0.874
                              # from the palm centre, the ceiling 0.89 away
  std: [0.01, 0.01, 0.7]      # position std 0.01; orientation std delta (default 0.7)
  particles: 30
  truncation: 2.0             # samples beyond 2 sigma are redrawn, as in CERRT

motion_noise:
  std: [0.0, 0.0, 0.0]        # no motion noise, as in the paper's experiment

goal:
  # "The object between the fingers", for theta near 0:
  # x: the finger inner edges are at -0.247 and +0.245 in the gripper frame and the object spans
  #    [-0.1685, 0.1745], so the object is between them for x in [-0.0705, 0.0785]; 1 cm margin.
  # y: the pads (tops at -0.665 and -0.642) are beside the object (top at -2.126) when
  #    y <= -2.126 + 0.642 = -1.484; the lower pad touches the floor (-2.50) at y = -2.50 + 0.757.
  # theta: within +-0.1 rad the fingers clear the object's top corners at these heights.
  min: [-0.06, -1.743, -0.1]
  max: [0.07, -1.484, 0.1]
  fraction: 1.0

planner:
  gamma: 0.7                  # the paper's value for this experiment
  goal_bias: 0.1
  time_budget: 60.0
  seed: 0
  # The model's contacts carry Coulomb friction, spread over the particles from 0.15 to 0.45, so
  # that a plan holds for a real gripper's friction rather than for one guess (the simulator's
  # default physics has 0.3); the goal is reached 2 cm inside its bounds, room for the execution's
  # error. Figures: benchmarks/results/README.md#friction-in-the-planners-model.
  model_friction: 0.3
  friction_spread: 0.5
  goal_margin: 0.02
