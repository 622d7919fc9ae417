"""Small pieces every layer of the core shares, importing nothing of the project: building
config dataclasses from YAML or ROS parameters (`config`), pacing timestamps against the
wall clock (`pacing`) and checking input vectors (`arrays`)."""
