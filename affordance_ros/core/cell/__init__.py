"""The robot cell's description, below motion, perception and the simulator: rigid-body
geometry helpers (`geometry`), the cell's dimensions and physics constants (`config`,
SimCellConfig: table, arm, hand, camera, object distribution), the generated URDF (`urdf`),
the hand's joints and tactile zones (`hand`) and the lifecycle of a PyBullet client
(`pybullet_client`). A hardware cell replaces the generated URDF with its own file; the rest
describes the simulated one."""
