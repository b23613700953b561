# Parameters of the pickplace_planner node (units: m, rad, s).
# Limits are per DOF: x, y, z (m/s, m/s^2, m/s^3), then rotation-vector rx, ry, rz (rad/s ...).
pickplace_planner:
  ros__parameters:
    max_velocity: [1.0, 1.0, 1.0, 1.5, 1.5, 1.5]
    max_acceleration: [5.0, 5.0, 5.0, 8.0, 8.0, 8.0]
    max_jerk: [50.0, 50.0, 50.0, 80.0, 80.0, 80.0]
    update_rate: 100.0
    default_blend_radius: 0.05
    default_blend_angle: 0.2
    blend_mode: "fast"
    frame_id: "world"
    joint_name: "end_effector"
    max_waypoints: 10000
    max_queued_goals: 8
