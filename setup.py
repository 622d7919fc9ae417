"""ament_python package affordance_ros: ROS-free core + thin rclpy node adapters."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "affordance_ros"

# One entry per node executable: `ros2 run affordance_ros <name>` resolves
# <prefix>/lib/affordance_ros/<name> (setup.cfg puts console scripts there).
NODES = {
    "tactile_preprocessor": "affordance_ros.nodes.tactile_preprocessor:main",
    "sim_bridge": "affordance_ros.nodes.sim_bridge:main",
    "motion_controller": "affordance_ros.nodes.motion_controller:main",
    "range_features": "affordance_ros.nodes.range_features:main",
    "primitive_discovery": "affordance_ros.nodes.primitive_discovery:main",
    "explorer": "affordance_ros.nodes.explorer:main",
    "affordance_learner": "affordance_ros.nodes.affordance_learner:main",
    "standin_driver": "affordance_ros.nodes.standin_driver:main",
    "session_recorder": "affordance_ros.nodes.session_recorder:main",
    "session_player": "affordance_ros.nodes.session_player:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={"affordance_ros.core.report": ["paper.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/urdf", glob("urdf/*.urdf")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="affordance_ros maintainers",
    maintainer_email="maintainers@affordance-ros.org",
    description="Developmental affordance learning (Ugur, Sahin & Oztop 2012) on ROS 2 Jazzy",
    license="Apache-2.0",
    entry_points={"console_scripts": [f"{name} = {target}" for name, target in NODES.items()]},
)
