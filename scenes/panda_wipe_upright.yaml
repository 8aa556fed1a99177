# Panda wiping the table around a block: tool orientation locked and the tool tip on a plane.
name: panda_wipe_upright
description: >
  Franka Panda (example-robot-data) moving a wiping tool across the table around a block
  and a post, two constraints at once: the hand's orientation is locked (tool axis
  straight down, fixed yaw) and the tool tip stays in a plane 3 cm above the table top.
  Four equalities leave a 3-dimensional manifold.
robot:
  name: panda
  locked: {panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}
obstacles:
  - {name: table, box: [1.4, 1.4, 0.04], pose: {xyz: [0.35, 0.0, -0.021]}, color: [0.55, 0.4, 0.25, 1]}
  - {name: block, box: [0.14, 0.24, 0.20], pose: {xyz: [0.48, 0.0, 0.10]}, color: [0.2, 0.4, 0.8, 1]}
  - {name: post, cylinder: {radius: 0.03, length: 0.60}, pose: {xyz: [0.22, 0.28, 0.30]}, color: [0.7, 0.3, 0.3, 1]}
start: [-0.282164, 0.595715, -0.251425, -2.121074, 0.319907, 2.68166, 0.005164]   # tool right of the block
goal: [0.771137, 0.586852, -0.19229, -2.124794, 0.245595, 2.691274, 1.173864]    # tool left of the block
constraints:
  space: TangentBundle             # Projected | Atlas | TangentBundle
  projection: nullspace            # plain | nullspace (null-space clearance after the projection)
  items:
    - type: orientation            # tool axis down, hand x along world x: locked
      name: tool_locked
      frame: panda_hand_tcp
      target: {rpy: [3.141592653589793, 0, 0]}
      tolerance: 0.001             # [rad]
    - type: plane                  # the tool tip 3 cm above the table top
      name: on_table
      frame: panda_hand_tcp
      point: [0, 0, 0.03]
      normal: [0, 0, 1]
      tolerance: 0.001             # [m]
planner:
  name: RRTConnect
  time_limit: 10
  seed: 0
