# A box in the corner of a small room: the walls next to it are surfaces to localise against.
# Same gripper as grasp.yaml. Units: metres and radians. Schema: docs/scenarios.md.
name: corner
description: >
  Grasp a box that stands 0.35 from the west wall of a narrow room, with uncertainty in x and theta.

world:
  bounds: {min: [-0.95, -2.50], max: [0.95, 0.34]}
  bodies:
    - name: ceiling
      box: {center: [0.0, 0.39], size: [2.0, 0.1]}
      surfaces: {bottom: ceiling}
    - name: floor
      box: {center: [0.0, -2.55], size: [2.0, 0.1]}
      surfaces: {top: floor}
    - name: west_wall
      box: {center: [-1.0, -1.105], size: [0.1, 3.09]}
      surfaces: {right: west_wall}
    - name: east_wall
      box: {center: [1.0, -1.105], size: [0.1, 3.09]}
      surfaces: {left: east_wall}
    - name: box
      # 0.3 wide, 0.35 tall, 0.35 from the west wall: x in [-0.60, -0.30], y in [-2.50, -2.15].
      box: {center: [-0.45, -2.325], size: [0.3, 0.35]}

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
  mean: [0.1, -0.55, 0.0]
  std: [0.08, 0.01, 0.3]
  particles: 30
  truncation: 2.0

motion_noise:
  std: [0.02, 0.02, 0.02]     # 2 % of each commanded motion

goal:
  # The box between the fingers at theta near 0: finger inner edges at -0.247 and +0.245, box x in
  # [-0.60, -0.30] gives x in [-0.545, -0.353]; 1 cm margin. y: pads beside the box
  # (y <= -2.15 + 0.642) and the lower pad above the floor (y >= -2.50 + 0.757).
  min: [-0.535, -1.743, -0.1]
  max: [-0.363, -1.508, 0.1]
  fraction: 1.0

planner:
  gamma: 0.7
  goal_bias: 0.1
  time_budget: 60.0
  seed: 0
