# MoveIt joint_limits.yaml for the Franka Panda: Franka's published limits
# (velocity as in example-robot-data's URDF; acceleration and jerk from Franka's datasheet).
default_velocity_scaling_factor: 1.0
default_acceleration_scaling_factor: 1.0
joint_limits:
  panda_joint1: {has_velocity_limits: true, max_velocity: 2.175, has_acceleration_limits: true, max_acceleration: 15.0, has_jerk_limits: true, max_jerk: 7500.0}
  panda_joint2: {has_velocity_limits: true, max_velocity: 2.175, has_acceleration_limits: true, max_acceleration: 7.5, has_jerk_limits: true, max_jerk: 3750.0}
  panda_joint3: {has_velocity_limits: true, max_velocity: 2.175, has_acceleration_limits: true, max_acceleration: 10.0, has_jerk_limits: true, max_jerk: 5000.0}
  panda_joint4: {has_velocity_limits: true, max_velocity: 2.175, has_acceleration_limits: true, max_acceleration: 12.5, has_jerk_limits: true, max_jerk: 6250.0}
  panda_joint5: {has_velocity_limits: true, max_velocity: 2.61, has_acceleration_limits: true, max_acceleration: 15.0, has_jerk_limits: true, max_jerk: 7500.0}
  panda_joint6: {has_velocity_limits: true, max_velocity: 2.61, has_acceleration_limits: true, max_acceleration: 20.0, has_jerk_limits: true, max_jerk: 10000.0}
  panda_joint7: {has_velocity_limits: true, max_velocity: 2.61, has_acceleration_limits: true, max_acceleration: 20.0, has_jerk_limits: true, max_jerk: 10000.0}
  panda_finger_joint1: {has_velocity_limits: true, max_velocity: 0.2, has_acceleration_limits: false, max_acceleration: 0}
  panda_finger_joint2: {has_velocity_limits: true, max_velocity: 0.2, has_acceleration_limits: false, max_acceleration: 0}
