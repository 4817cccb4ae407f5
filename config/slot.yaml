# A slot between two blocks: the right finger has to go down into it.
# Same gripper as grasp.yaml. Units: metres and radians. Schema: docs/scenarios.md.
name: slot
description: >
  Put the right finger into a 0.32 wide slot between two blocks (0.037 clearance on each side of the
  finger), starting with uncertainty in x and theta.

world:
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
    - name: left_block
      # x in [-0.10, 0.20], y in [-2.50, -2.20]
      box: {center: [0.05, -2.35], size: [0.3, 0.3]}
    - name: right_block
      # x in [0.52, 1.00], y in [-2.50, -2.20]: the slot is x in [0.20, 0.52]
      box: {center: [0.76, -2.35], size: [0.48, 0.3]}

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
  mean: [0.0, -0.55, 0.0]
  std: [0.05, 0.01, 0.2]
  particles: 30
  truncation: 2.0

motion_noise:
  std: [0.0, 0.0, 0.0]

goal:
  # The right finger (outer edge +0.491, inner edge +0.245 in the gripper frame) inside the slot
  # [0.20, 0.52]: x in [-0.045, 0.029] at theta 0; 5 mm margin. The right pad (bottom -0.734) below
  # the slot top -2.20 by at least 5 cm: y <= -2.20 - 0.05 + 0.734; the left pad (bottom -0.757)
  # above the floor: y >= -2.50 + 0.757. theta within +-0.03 keeps the finger clear of the walls.
  min: [-0.04, -1.743, -0.03]
  max: [0.024, -1.516, 0.03]
  fraction: 1.0

planner:
  gamma: 0.7
  goal_bias: 0.1
  time_budget: 60.0
  seed: 0
