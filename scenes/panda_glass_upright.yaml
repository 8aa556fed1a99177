# Panda carrying a glass upright: from the table, past a bottle and a jar, into a shelf compartment.
# The tool axis (panda_hand_tcp z, the approach axis) stays within 2 degrees of straight down
# for the whole motion: a cone constraint, so the arm may tilt anywhere inside it. The glass
# is attached to the hand between the fingers: it is checked against the shelf, the bottle,
# the jar and the arm like any link.
name: panda_glass_upright
description: >
  Franka Panda (example-robot-data) moving a held glass (a cylinder attached to the hand
  between the fingers) from the table into the lower compartment of a shelf, past a
  bottle and a jar, with the tool axis kept within 2 degrees of vertical (see
  docs/constraints.md).
robot:
  name: panda
  locked: {panda_finger_joint1: 0.035, panda_finger_joint2: 0.035}
attached:
  # 6 cm wide, 10 cm tall; from 3 cm above the fingertips to 7 cm below them (hand z points down)
  - name: glass
    link: panda_hand
    cylinder: {radius: 0.03, length: 0.10}
    pose: {xyz: [0, 0, 0.1234]}        # T_panda_hand_glass: the TCP is at z = 0.1034
    touch_links: [panda_leftfinger, panda_rightfinger]
    color: [0.7, 0.85, 0.95, 0.6]
obstacles:
  - {name: table, box: [1.4, 1.4, 0.04], pose: {xyz: [0.35, 0.0, -0.021]}, color: [0.55, 0.4, 0.25, 1]}
  - {name: shelf_bottom, box: [0.36, 0.8, 0.02], pose: {xyz: [0.73, 0.15, 0.20]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: shelf_top, box: [0.36, 0.8, 0.02], pose: {xyz: [0.73, 0.15, 0.76]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: shelf_back, box: [0.02, 0.8, 0.78], pose: {xyz: [0.92, 0.15, 0.39]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: shelf_left, box: [0.36, 0.02, 0.78], pose: {xyz: [0.73, 0.56, 0.39]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: shelf_right, box: [0.36, 0.02, 0.78], pose: {xyz: [0.73, -0.26, 0.39]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: bottle, cylinder: {radius: 0.04, length: 0.36}, pose: {xyz: [0.50, -0.38, 0.18]}, color: [0.2, 0.5, 0.3, 1]}
  - {name: jar, cylinder: {radius: 0.05, length: 0.20}, pose: {xyz: [0.38, -0.20, 0.10]}, color: [0.7, 0.5, 0.2, 1]}
start: [-1.533, 0.87, 0.77, -1.584, -0.695, 2.161, 1.528]    # hand low over the table, right of the bottle
goal: [-0.264, 0.769, 0.745, -1.186, -0.502, 1.776, 1.32]      # hand in the shelf compartment
constraints:
  space: TangentBundle             # Projected | Atlas | TangentBundle
  projection: nullspace            # plain | nullspace (null-space clearance after each projection)
  items:
    - type: axis                   # the tool axis stays in a cone around straight down
      name: glass_upright
      frame: panda_hand_tcp
      axis: [0, 0, 1]              # the approach axis, in the frame
      direction: [0, 0, -1]        # world: down
      angle_deg: 2
      tolerance: 0.001             # [rad] beyond the cone, anywhere along the path
planner:
  name: RRTConnect
  time_limit: 10
  seed: 0
