# Stand-in for the Motoman / Gifu / SR-4000 drivers (affordance_ros standin_driver): kinematic
# arm + hand, all-false tactile zones, a ray-cast range camera. Not the simulator: wall-clock
# ROS time (no /clock), no sim-only services. Fields below "core" mirror
# affordance_ros.core.drivers.standin.StandinConfig (test/core/test_standin.py keeps them equal and
# equal to config/sim_cell.yaml). Units: m, rad, s, Hz; world frame of the sim cell (+z up).
standin_driver:
  ros__parameters:
    # node
    joint_state_rate: 100.0        # [Hz] /joint_states (sim_bridge: 240)
    tactile_rate: 100.0            # [Hz] /tactile/contacts (sim_bridge: 240)
    camera_rate: 2.0               # [Hz] depth + confidence + camera_info (one stamp); 0 = off
    camera_noise: true             # ~1 cm depth noise like the SR-4000
    render_without_subscribers: false
    world_frame: world             # frame of /camera/pose
    urdf_file: ""                  # joint limits; "" = installed urdf/cell.urdf, none = no limits
    qos_depth: 1000               # reliable keep-last writers: ~4 s of 240 Hz a slow recorder may lag
    # core: camera (= sim_cell.yaml camera)
    camera_width: 176
    camera_height: 144
    deg_per_pixel: 0.23
    camera_position: [1.85, 0.0, 2.0]
    camera_target: [0.65, 0.0, 0.8]
    min_range: 0.1
    max_range: 5.0
    noise_sigma: 0.01
    noise_low_confidence_gain: 1.0
    grazing_angle_deg: 80.0
    edge_jump_min: 0.02
    edge_jump_max: 0.06
    # core: scene (= sim_cell.yaml table, object_spot, objects size range)
    table_near_edge_x: 0.4
    table_depth_x: 0.7
    table_width_y: 1.0
    table_center_y: 0.0
    table_height: 0.75
    table_thickness: 0.04
    object_spot: [0.65, 0.0]
    object_size_min: 0.08
    object_size_max: 0.4
    # core: robot
    rest_pose: [-0.5, 0.4, 0.0, 2.0, 0.0, -0.83, 0.0]   # = sim arm rest pose
    hand_max_velocity: 2.0         # [rad/s] finger speed cap (= sim_bridge hand_max_velocity)
    seed: 0                        # camera noise, random object requests
