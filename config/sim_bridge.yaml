# PyBullet stand-in for the arm, hand and range camera (affordance_ros sim_bridge).
sim_bridge:
  ros__parameters:
    sim_config_file: ""          # SimCellConfig YAML; "" = built-in defaults (= config/sim_cell.yaml)
    seed: 0                      # seeds objects, camera noise and IK restarts
    real_time_factor: 1.0        # 1 = wall-clock pace, 10 = 10x faster, 0 = as fast as possible
    clock_rate: 100.0            # [Hz of sim time] /clock; every use_sim_time node takes each one
    joint_state_rate: 240.0      # [Hz] /joint_states
    tactile_rate: 240.0          # [Hz] /tactile/contacts
    camera_rate: 2.0             # [Hz] depth + confidence + camera_info (one stamp); 0 = off
    camera_noise: true           # ~1 cm depth noise of the SR-4000
    render_without_subscribers: false  # render frames nobody subscribed to (benchmarks only)
    hand_max_velocity: 2.0       # [rad/s] finger servo limit = the controller's fastest ramp (opening):
                                 # setpoints that arrive in bursts move the fingers no faster
    world_frame: world           # frame of /camera/pose
    status_period: 10.0          # [s wall] progress log line; 0 = silent
    qos_depth: 1000               # reliable keep-last writers: ~4 s of 240 Hz a slow recorder may lag
