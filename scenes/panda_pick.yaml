# Panda picking a can from a table: a free-space plan to above it, then a straight line down.
#   planner plan scenes/panda_pick.yaml --trajectory --json above.json
#   planner cartesian scenes/panda_pick.yaml --start-from above.json --frame panda_hand_tcp \
#       --waypoint 0.55 0.0 0.09 1 0 0 0 --trajectory --json approach.json --html approach.html
name: panda_pick
description: Franka Panda (example-robot-data) reaching over a crate to above a can, then straight down to grasp it.
robot:
  name: panda
  locked: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}   # fingers open: 8 cm
obstacles:
  - {name: table, box: [1.4, 1.2, 0.04], pose: {xyz: [0.35, 0.0, -0.021]}, color: [0.55, 0.4, 0.25, 1]}
  - {name: can, cylinder: {radius: 0.025, length: 0.12}, pose: {xyz: [0.55, 0.0, 0.06]}, color: [0.85, 0.2, 0.2, 1]}
  - {name: crate, box: [0.16, 0.3, 0.25], pose: {xyz: [0.35, -0.3, 0.125]}, color: [0.35, 0.5, 0.7, 1]}
  - {name: post, cylinder: {radius: 0.03, length: 0.6}, pose: {xyz: [0.3, 0.3, 0.3]}, color: [0.7, 0.7, 0.7, 1]}
limits:
  file: limits/panda_joint_limits.yaml   # MoveIt joint_limits.yaml: Franka's published limits
start: [-1.2, 0.3, 0.0, -2.0, 0.0, 2.3, -0.4]   # hand low on the right, beside the crate
goal:                                             # 10 cm above the grasp, pointing down
  {frame: panda_hand_tcp, xyz: [0.55, 0.0, 0.19], quat: [1, 0, 0, 0], position_tolerance: 0.001, orientation_tolerance: 0.01}
planner: {name: RRTConnect, time_limit: 10, seed: 0}
