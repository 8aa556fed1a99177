# Panda carrying a box out of the lower compartment of a shelf into the upper one.
# The box (5 x 5 x 12 cm) is attached to the hand, held between the fingers with its long
# axis along the approach axis: it is checked against the shelf, the table and the arm like
# any link, and may touch only the hand's fingers (its own link, panda_hand, is allowed too).
name: panda_box_carry
description: >
  Franka Panda (example-robot-data) carrying a grasped box (attached to the hand) out of
  the lower compartment of a shelf into the upper one.
robot:
  name: panda            # example-robot-data's Panda; planning group "arm" (7 joints)
  locked: {panda_finger_joint1: 0.025, panda_finger_joint2: 0.025}
attached:
  - name: carried_box
    link: panda_hand
    box: [0.05, 0.05, 0.12]
    pose: {xyz: [0, 0, 0.115]}         # T_panda_hand_box: centred 1 cm past the TCP (z = 0.1034)
    touch_links: [panda_leftfinger, panda_rightfinger]
    color: [0.9, 0.5, 0.1, 1]
obstacles:
  - {name: table, box: [1.4, 1.2, 0.04], pose: {xyz: [0.35, 0.0, -0.021]}, color: [0.55, 0.4, 0.25, 1]}
  - {name: shelf_bottom, box: [0.35, 0.9, 0.02], pose: {xyz: [0.72, 0.0, 0.20]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: shelf_middle, box: [0.35, 0.9, 0.02], pose: {xyz: [0.72, 0.0, 0.52]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: shelf_top, box: [0.35, 0.9, 0.02], pose: {xyz: [0.72, 0.0, 0.84]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: shelf_back, box: [0.02, 0.9, 0.86], pose: {xyz: [0.905, 0.0, 0.43]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: shelf_left, box: [0.35, 0.02, 0.86], pose: {xyz: [0.72, 0.46, 0.43]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: shelf_right, box: [0.35, 0.02, 0.86], pose: {xyz: [0.72, -0.46, 0.43]}, color: [0.8, 0.8, 0.75, 1]}
  - {name: box_on_table, box: [0.12, 0.12, 0.12], pose: {xyz: [0.35, -0.45, 0.06]}, color: [0.2, 0.4, 0.8, 1]}
start: [0.981, 0.381, -0.849, -2.047, -2.89, 2.438, 0.879]     # box in the lower compartment
goal: [-0.207, 0.222, -0.269, -1.571, -1.126, 3.666, -1.223]  # box in the upper compartment
planner:
  name: RRTConnect
  time_limit: 10
  seed: 0
