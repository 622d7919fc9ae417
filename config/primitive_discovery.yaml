# Phase I primitive discovery (affordance_ros primitive_discovery). Discovery settings equal
# affordance_ros.core.phase1.discovery.DiscoveryConfig.
primitive_discovery:
  ros__parameters:
    output_dir: affordance_output/phase1   # executions.jsonl (append-only), primitives.json,
                                           # table_i.md/.csv, figure5_*.png
    primitives_file: ""          # publish these primitives at start ("" = none until discovery)
    discover_every: 0            # also discover after every N executions (0 = on request only)
    write_report: true
    parent_behaviors: [swing_hand]   # executions of these behaviours are discovery input
    buffer_seconds: 120.0        # [s] touch samples kept for assembling executions
    finalize_timeout: 1.0        # [s stream time] wait for late samples after an execution ends
    onf_duration: 0.15           # [s] touch shorter than this is ONF (as in touch perception)
    min_segment_samples: 3       # direction / reflex cuts closer than this to another cut merge
    min_group_fraction: 0.03     # groups from fewer than this share of executions are noise
    min_group_count: 3           # ... or from fewer executions than this
