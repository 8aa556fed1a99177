# Baxter, both arms (14 joints), moving each hand from one shelf compartment to another:
# the left hand from the lower-left to the upper-left compartment, the right hand from the
# upper-right to the lower-right one, both at once.
name: baxter_shelf
description: Baxter (example-robot-data) with both arms as one 14-joint planning group, at a four-compartment shelf.
robot:
  name: baxter
  # Baxter's SRDF has only a whole_body group: the planning group is both arms' joints
  joints: [left_s0, left_s1, left_e0, left_e1, left_w0, left_w1, left_w2,
           right_s0, right_s1, right_e0, right_e1, right_w0, right_w1, right_w2]
obstacles:
  - {name: back, box: [0.02, 1.5, 1.0], pose: {xyz: [1.11, 0.0, 0.0]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: board_low, box: [0.30, 1.5, 0.02], pose: {xyz: [0.95, 0.0, -0.35]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: board_mid, box: [0.30, 1.5, 0.02], pose: {xyz: [0.95, 0.0, 0.02]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: board_top, box: [0.30, 1.5, 0.02], pose: {xyz: [0.95, 0.0, 0.40]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: side_left, box: [0.30, 0.02, 1.0], pose: {xyz: [0.95, 0.75, 0.0]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: side_right, box: [0.30, 0.02, 1.0], pose: {xyz: [0.95, -0.75, 0.0]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: divider, box: [0.30, 0.02, 1.0], pose: {xyz: [0.95, 0.0, 0.0]}, color: [0.8, 0.8, 0.75, 1]}
# left hand in the lower-left compartment, right hand in the upper-right one
start: [-0.512, 0.423, -0.038, 0.821, 0.305, -1.249, -0.063,
        -0.363, 0.044, 1.093, 1.926, 2.56, 0.916, 2.122]
# left hand in the upper-left compartment, right hand in the lower-right one
goal: [-0.958, -0.536, 0.506, 2.0, -3.047, 1.447, 2.698,
       -0.085, 0.785, 1.048, 0.77, -1.564, -0.889, -0.244]
planner:
  name: RRTConnect
  time_limit: 10
  seed: 0
