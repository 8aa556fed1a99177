# Panda sliding its tool tip along a plane 12 cm above the table, around a block and past a post.
name: panda_table_slide
description: >
  Franka Panda (example-robot-data) sliding its tool tip across the table in a plane 12 cm
  above the table top, from one side of a block to the other, past a post: a plane
  constraint (one equality) on the tool point; the hand's orientation is free.
robot:
  name: panda
  locked: {panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}
obstacles:
  - {name: table, box: [1.4, 1.4, 0.04], pose: {xyz: [0.35, 0.0, -0.021]}, color: [0.55, 0.4, 0.25, 1]}
  - {name: block, box: [0.14, 0.24, 0.20], pose: {xyz: [0.48, 0.0, 0.10]}, color: [0.2, 0.4, 0.8, 1]}
  - {name: post, cylinder: {radius: 0.03, length: 0.60}, pose: {xyz: [0.22, 0.28, 0.30]}, color: [0.7, 0.3, 0.3, 1]}
start: [-0.452, 0.370106, -0.104996, -2.164071, 0.066, 2.530983, 0.488]   # tool tip right of the block
goal: [0.235, 0.388507, 0.319936, -2.160351, -0.206, 2.520917, 0.51]      # tool tip left of the block
constraints:
  space: TangentBundle             # Projected | Atlas | TangentBundle
  projection: nullspace            # plain | nullspace (null-space clearance after the projection)
  items:
    - type: plane                  # the tool tip stays 12 cm above the table top
      name: slide_plane
      frame: panda_hand_tcp
      point: [0, 0, 0.12]
      normal: [0, 0, 1]
      tolerance: 0.001             # [m]
planner:
  name: RRTConnect
  time_limit: 10
  seed: 0
