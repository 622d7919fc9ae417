# Experiment orchestrator (affordance_ros explorer): the fields of
# affordance_ros.core.phase2.exploration.ExplorerConfig. Phase I settings (phase1.*) equal
# affordance_ros.core.phase1.exploration.Phase1Config; the batch mode (python -m
# affordance_ros.tools.phase1_batch) reads the same section, so both run the same trials.
explorer:
  ros__parameters:
    run: phase1                  # phase1 | phase2 | check | scene, comma-separated; all | idle
    operator_mode: false         # true on hardware: no sim services, an operator places objects
                                 # and calls ~/object_placed before every trial
    exit_when_done: true
    output_dir: affordance_output/explorer   # phase1_trials.jsonl (append-only, resumable)
    trial_limit: 0               # run only the first N trials (0 = all)
    home_after_trial: false      # home after every Phase II grasp; the sim's ~/reset puts the
                                 # arm at rest anyway (operator mode: always home)
    phase1:
      seed: 0
      open_trials: 300           # swing-hand executions with the hand open ...
      clenched_trials: 100       # ... and with a clenched fist
      min_speed: 0.0             # [m/s] V ~ U[min_speed, max_speed]
      max_speed: 0.7
      alpha: 0.0                 # [rad] approach azimuth of Phase I
      reflex_disable_probability: 0.3   # trials whose reflex is disabled at a random moment
      position_jitter: 0.005     # [m] object placement error (x, y)
      yaw_jitter: 0.05           # [rad]
      teleport_prepare: true     # batch mode: arm put at the swing's start pose (no ~1.5 s prepare)
    phase2:                      # = affordance_ros.core.phase2.exploration.Phase2Config
      preset: ""                 # quick (150/30/30) | default (600/120/120) | paper (2000/400/400)
      seed: 0
      boxes: 600
      cylinders: 120
      spheres: 120
      size_min: 0.08             # [m] smallest object dimension
      size_max: 0.40             # [m] largest object dimension
      size_sampling: per_dimension    # every dimension uniform | largest_uniform (the largest uniform, the others up to it)
      alpha_max: 0.5             # [rad] approach direction alpha ~ U[-alpha_max, alpha_max]
      settle_time: 0.3           # [s] of cell time after placing, before the f0 frame
      home_duration: 1.0         # [s] batch mode: joint move to rest after the retreat
      observe_hold: 0.3          # [s] still before the first f_after frame
      observe_after: hold        # f_after: hold (observe_hold after the grasp, the paper's) | settled (scene at rest)
      stable_tolerance: 0.01     # [m] f_after: the object centre moved less than this between frames
      stable_interval: 0.5       # [s] between the frames compared (a roll beyond the sensor noise)
      max_observe_time: 8.0      # [s] settled: give up waiting for the scene to settle (a ball rolls off in 4-8 s)
      observe_until: rest        # batch mode: settle/observe end on the objects' rest | frames (as the graph)
      rest_time: 0.1             # [s] rest = objects below objects.moving_speed for this long
      home_after_observe: false  # batch mode, observe_at grasp_end: false ends the trial at f_after
      camera_noise: true         # batch mode: SR-4000 depth noise on f0 / f_after frames
      teleport_prepare: true     # batch mode: arm put at the grasp's start pose (no ~1.5 s prepare)
      trajectory_point_rate: 20.0  # [Hz] batch mode: IK point rate of the grasp plan
      reach_object_height: true  # the grasp reaches at the perceived centre's height
      observe_at: grasp_end      # f_after seen at: grasp_end (hand at the object) | home
      self_filter: true          # batch mode: mask the robot's links in every frame
      behavior_signature: "open off->on reflex towards_object"   # the grasp, by its descriptor
    perception_timeout: 10.0     # [s wall] for a /perception/objects frame
    train_after_phase2: true     # call the learner's ~/train when Phase II is done
    check:                       # live /predict_effect checks on new objects (run: check / all)
      count: 20
      seed: 1000
    scene:                       # scene mode (run: scene / all): objects at once, predicted, grasped in turn
      scenes: 1
      objects: 4                 # per scene, placed without overlap
      seed: 3000
      size_min: 0.08             # [m] every dimension uniform in [size_min, size_max]
      size_max: 0.14
      alpha_max: 0.25            # [rad] each object's approach direction ~ U[-alpha_max, alpha_max]
      area_centre: [0.56, -0.13] # [m] x, y of the area the objects stand in (all of it reachable)
      area: [0.28, 0.62]         # [m] its x, y extent
      min_gap: 0.04              # [m] between two objects' footprint circles
      track_distance: 0.10       # [m] re-perceiving: a detection this close to an object's last centre is it
      max_displacement: 0.5      # [m] how far the grasped object (f_after) or a knocked one (re-perceiving) may have gone
      view_from_spot: true       # predict/categorise each object as seen at the trial spot, where the model learned
    categorize_service: /affordance_learner/categorize_effect
    learner_train_service: /affordance_learner/train
    trial_object:                # the small object of Phase I
      shape: box
      dimensions: [0.05, 0.05, 0.07]   # [m]
      mass: 0.2                  # [kg]
    object_spot: [0.65, 0.0]     # [m] x, y of the fixed reachable spot (robot base frame)
    settle_time: 0.3             # [s wall] after spawning, before the swing
    action_timeout: 60.0         # [s wall] per execution
    service_timeout: 10.0        # [s wall]
    discovery_timeout: 300.0     # [s wall] discovery + report
    sim_bridge: /sim_bridge      # prefix of the sim-only services (~/reset, ~/spawn_object)
    tactile_reset_service: /tactile_preprocessor/reset
    discovery_service: /primitive_discovery/run_discovery
    behavior_action: /motion_controller/execute_behavior
