# Minimum-jerk swing-hand + palmar grasp reflex (affordance_ros motion_controller).
# Names and values equal affordance_ros.core.motion.MotionConfig (test/core/test_swing_hand_sim.py
# checks it). Units: m, s, rad, m/s, rad/s, Hz; positions in the robot base frame (+x towards
# the table, +z up). V = palm peak speed on the reach; alpha = approach azimuth from +x.
motion_controller:
  ros__parameters:
    # control and planning
    control_rate: 240.0            # Hz reflex / hand-command tick (sim: every physics step)
    trajectory_point_rate: 60.0    # Hz JointTrajectory point spacing
    ik_position_tolerance: 0.005   # m plan fails beyond this
    ik_orientation_tolerance: 0.05 # rad
    # timing
    prepare_duration: 1.0          # s current pose -> swing start pose, at least (0: already there)
    prepare_clearance: 0.08        # m the prepare move comes down onto the start pose from this far
                                   # above the object's top (< 0: one joint move straight there)
    prepare_descent_speed: 0.4     # m/s palm peak speed of that descent
    hold_duration: 0.5             # s still after the withdraw (outcome settles)
    touch_stop_hold: 1.0           # s still after a primitive stopped on touch (grasp closes)
    touch_stop_decel: 0.05         # s slowing down along the path to that stop
    touch_stop_on_contact: true    # stop at the first contact (PENDING), not when ON is decided
    touch_stop_press: 0.005        # m the palm creeps on along its path during the hold
    min_swing_duration: 0.4        # s reach / withdraw duration bounds; V -> 0 gives the max
    max_swing_duration: 4.0
    max_speed: 0.7                 # m/s largest accepted V
    # poses
    rest_pose: [-0.5, 0.4, 0.0, 2.0, 0.0, -0.83, 0.0]   # rad, = sim arm rest pose
    default_object_position: [0.65, 0.0, 0.785]        # m, centre of the 5x5x7 cm box at the spot
    default_object_half_extent: 0.025  # m half depth of the object along the approach
    table_height: 0.75             # m
    palm_clearance: 0.055          # m min palm-centre height above the table (palm is 8.8 cm wide)
    # swing-hand geometry along d(alpha)
    approach_distance: 0.175       # m palm start -> object's near face
    overshoot: 0.015               # m reach ends this far past the object centre
    grasp_offset: 0.015            # m object centre this far from the palm centre, towards the fingers
    withdraw_distance: 0.15        # m carry point: back from the object centre...
    withdraw_lift: 0.2             # m ...and up
    withdraw_speed_ratio: 1.0      # withdraw palm peak speed = ratio x V
    # built-in home: back off the object, then a joint move to home_pose (effects are
    # observed from there: a carried object hangs beside the table, out of the camera's ROI)
    home_pose: [-1.2, 0.4, 0.0, 2.0, 0.0, -0.83, 0.0]  # rad, palm at (0.23, -0.59, 1.32)
    home_retreat_distance: 0.1     # m palm back along its approach direction...
    home_retreat_lift: 0.1         # m ...and up
    home_retreat_speed: 0.3        # m/s palm peak speed of the retreat
    # palmar grasp reflex
    closing_speed: 0.8             # rad/s omega (sets the grasp/hit threshold, ~0.22 m/s)
    opening_speed: 2.0             # rad/s when the disabled reflex opens the hand
    trigger_requires_binary: true  # trigger = palm_contact and binary touch
    max_lead: 0.3                  # rad closing setpoints lead the measured fingers by at most this
