"""The whole developmental graph on the simulated cell (PyBullet sim_bridge).

    ros2 launch affordance_ros sim_cell.launch.py [real_time_factor:=1.0] [record:=true]
        [output_dir:=recordings] [use_sim_time:=true] [explorer_run:=phase1] [log_level:=info]

`explorer_run:=idle` brings the cell up without an experiment: drive it yourself with
`ros2 action send_goal /motion_controller/execute_behavior ...` and `ros2 service call`.

Every node reads config/<executable>.yaml from this package's share directory; sim_bridge also
reads the cell description config/sim_cell.yaml. All nodes but sim_bridge (the clock source)
run on sim time from /clock.
"""

from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription

PACKAGE = "affordance_ros"


def config(name):
    return PathJoinSubstitution([FindPackageShare(PACKAGE), "config", name])


def generate_launch_description():
    use_sim_time = LaunchConfiguration("use_sim_time")
    sim_time = {"use_sim_time": ParameterValue(use_sim_time, value_type=bool)}
    log = ["--log-level", LaunchConfiguration("log_level")]
    return LaunchDescription([
        DeclareLaunchArgument("use_sim_time", default_value="true",
                              description="nodes follow sim_bridge's /clock"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0",
                              description="sim pace: 1 = wall clock, 0 = as fast as possible"),
        DeclareLaunchArgument("record", default_value="false",
                              description="also start session_recorder (MCAP bag)"),
        DeclareLaunchArgument("output_dir", default_value="recordings",
                              description="session_recorder output folder"),
        DeclareLaunchArgument("explorer_run", default_value="phase1",
                              description="explorer stages: phase1 | phase2 | check | all, "
                              "comma-separated; idle = the cell waits for your goals"),
        DeclareLaunchArgument("log_level", default_value="info",
                              description="log level of every node: debug, info, warn, error"),

        Node(package=PACKAGE, executable="sim_bridge", name="sim_bridge", output="screen",
             ros_arguments=log,
             parameters=[config("sim_bridge.yaml"), {
                 "sim_config_file": config("sim_cell.yaml"),
                 "real_time_factor": ParameterValue(LaunchConfiguration("real_time_factor"),
                                                    value_type=float)}]),
        Node(package=PACKAGE, executable="tactile_preprocessor", name="tactile_preprocessor",
             output="screen", ros_arguments=log,
             parameters=[config("tactile_preprocessor.yaml"), sim_time]),
        Node(package=PACKAGE, executable="range_features", name="range_features",
             output="screen", ros_arguments=log,
             parameters=[config("range_features.yaml"), sim_time]),
        Node(package=PACKAGE, executable="motion_controller", name="motion_controller",
             output="screen", ros_arguments=log,
             parameters=[config("motion_controller.yaml"), sim_time]),
        Node(package=PACKAGE, executable="primitive_discovery", name="primitive_discovery",
             output="screen", ros_arguments=log,
             parameters=[config("primitive_discovery.yaml"), sim_time]),
        Node(package=PACKAGE, executable="affordance_learner", name="affordance_learner",
             output="screen", ros_arguments=log,
             parameters=[config("affordance_learner.yaml"), sim_time]),
        Node(package=PACKAGE, executable="explorer", name="explorer", output="screen",
             ros_arguments=log,
             parameters=[config("explorer.yaml"), sim_time, {
                 "operator_mode": False, "run": LaunchConfiguration("explorer_run")}]),
        Node(package=PACKAGE, executable="session_recorder", name="session_recorder",
             output="screen", ros_arguments=log,
             condition=IfCondition(LaunchConfiguration("record")),
             parameters=[config("session_recorder.yaml"), sim_time, {
                 "output_dir": ParameterValue(LaunchConfiguration("output_dir"),
                                              value_type=str)}]),
    ])
