# Session recorder (affordance_ros session_recorder): rosbag2-compatible MCAP bag directory.
# Mirrors affordance_ros.core.recording.config.RecorderConfig. Lists: give them as
# -p topics:="[/a, /b]" or here (rcl's YAML parser rejects empty lists, so leave them out).
session_recorder:
  ros__parameters:
    output_dir: recordings       # the bag directory <output_dir>/<bag_name> is created
    bag_name: ""                 # "" = session_<YYYYmmdd-HHMMSS>; files <bag_name>_0.mcap, ...
    overwrite: false             # refuse to replace an existing recording
    # topics: [/joint_states, /tactile/signal]   # exact names; none and no regex = all topics
    regex: ""                    # record topics matching this too (re.search)
    exclude:                     # never record these (re.search); debug images cost CPU in
      - ^/perception/debug_image$  # range_features (it renders them only while subscribed)
      - ^/parameter_events$
    include_hidden_topics: false # action internals (/x/_action/...)
    max_file_size: 0             # [bytes] split into the next .mcap file; 0 = never
    max_file_duration: 0.0       # [s] split into the next .mcap file; 0 = never
    chunk_size: 524288           # [bytes] a SIGKILL loses at most the chunk being filled
    chunk_interval: 1.0          # [s] ... or at most this much recording
    compression: zstd            # per chunk: zstd, lz4, none
    queue_depth: 1000            # subscription depth: 1 s of slack at 1 kHz
    discovery_period: 0.5        # [s] graph poll for new topics
    status_period: 10.0          # [s] progress log line; 0 = silent
