"""The ROS-free core: every algorithm of the experiment, one concept per package.

Layers, lowest first (each imports only from those before it; `.importlinter` checks it):

- `common/`: config dataclasses from YAML / parameters, pacing against the wall clock.
- `cell/`: the robot cell's description — geometry helpers, dimensions (SimCellConfig), the
  generated URDF, the hand's joints and tactile zones. Shared by motion, perception and sim.
- `recording/`: rosbag2-compatible MCAP bags and append-only JSONL datasets.
- `perception/`: range images (Algorithm 1, the robot self-filter) and touch (Sec. II-B-1).
- `motion/`: kinematics, minimum-jerk swing-hand, the palmar grasp reflex. Never the simulator.
- `sim/`: the PyBullet cell and range camera that stand in for the hardware.
- `drivers/`: the stand-in hardware driver's core.
- `phase1/`: Phase I — swing-hand exploration, segmentation at touch changes, discovery, report.
- `phase2/`: Phase II — grasp exploration, relation instances, X-means and Algorithm 2, the
  effect predictor and its model file, learning.
- `offline/`: both phases rebuilt from a recorded session.
- `report/`: the run report's document and figures.
"""
