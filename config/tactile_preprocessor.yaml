# Touch perception (paper Sec. II-B-1). Mirrors affordance_ros.core.perception.tactile.TactileConfig.
tactile_preprocessor:
  ros__parameters:
    window_size: 50        # N of the Gaussian window G(N, sigma) [samples]; its first half is used
    sigma: 0.5
    normalize_window: true # weights sum to 1: convolved stays in raw's units ([0, 1])
    threshold: 0.02        # binary = convolved > threshold
    onf_duration: 0.15     # [s] an active segment shorter than this is ONF ("touched briefly")
    num_zones: 16
    palm_zone: palm        # zone whose contact drives the palmar grasp reflex
    qos_depth: 1000        # reliable keep-last writers: ~4 s of 240 Hz a slow recorder may lag
    throttle_rate: 20.0    # [Hz] /tactile/signal_throttle: the newest sample, for readers of the current touch
