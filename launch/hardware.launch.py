"""The developmental graph on the real cell: the same nodes as sim_cell.launch.py without
sim_bridge. The Motoman / Gifu / SR-4000 drivers (docs/hardware.md) are started separately
and must publish the topics sim_bridge publishes; everything runs on wall-clock time.

    ros2 launch affordance_ros hardware.launch.py [operator_mode:=true] [record:=true]
        [output_dir:=recordings] [standin:=false] [explorer_run:=phase1] [log_level:=info]

operator_mode: the explorer does not spawn objects; it waits for one to appear on
/perception/objects and for the operator to confirm (docs/hardware.md). standin:=true starts
standin_driver (kinematic arm, synthetic range camera) in place of the drivers, to try the
graph without a robot.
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
    wall_time = {"use_sim_time": False}  # no /clock on hardware
    log = ["--log-level", LaunchConfiguration("log_level")]
    return LaunchDescription([
        DeclareLaunchArgument("operator_mode", default_value="true",
                              description="explorer waits for an operator-placed object"),
        DeclareLaunchArgument("record", default_value="false",
                              description="also start session_recorder (MCAP bag)"),
        DeclareLaunchArgument("output_dir", default_value="recordings",
                              description="session_recorder output folder"),
        DeclareLaunchArgument("standin", default_value="false",
                              description="start standin_driver in place of the drivers"),
        DeclareLaunchArgument("explorer_run", default_value="phase1",
                              description="explorer stages: phase1 | phase2 | check | all, "
                              "comma-separated; idle = the cell waits for your goals"),
        DeclareLaunchArgument("log_level", default_value="info",
                              description="log level of every node: debug, info, warn, error"),

        Node(package=PACKAGE, executable="standin_driver", name="standin_driver",
             output="screen", ros_arguments=log,
             condition=IfCondition(LaunchConfiguration("standin")),
             parameters=[config("standin_driver.yaml")]),
        Node(package=PACKAGE, executable="tactile_preprocessor", name="tactile_preprocessor",
             output="screen", ros_arguments=log,
             parameters=[config("tactile_preprocessor.yaml"), wall_time]),
        Node(package=PACKAGE, executable="range_features", name="range_features",
             output="screen", ros_arguments=log,
             parameters=[config("range_features.yaml"), wall_time]),
        Node(package=PACKAGE, executable="motion_controller", name="motion_controller",
             output="screen", ros_arguments=log,
             parameters=[config("motion_controller.yaml"), wall_time]),
        Node(package=PACKAGE, executable="primitive_discovery", name="primitive_discovery",
             output="screen", ros_arguments=log,
             parameters=[config("primitive_discovery.yaml"), wall_time]),
        Node(package=PACKAGE, executable="affordance_learner", name="affordance_learner",
             output="screen", ros_arguments=log,
             parameters=[config("affordance_learner.yaml"), wall_time]),
        Node(package=PACKAGE, executable="explorer", name="explorer", output="screen",
             ros_arguments=log,
             parameters=[config("explorer.yaml"), wall_time, {
                 "operator_mode": ParameterValue(LaunchConfiguration("operator_mode"),
                                                 value_type=bool),
                 "run": LaunchConfiguration("explorer_run")}]),
        Node(package=PACKAGE, executable="session_recorder", name="session_recorder",
             output="screen", ros_arguments=log,
             condition=IfCondition(LaunchConfiguration("record")),
             parameters=[config("session_recorder.yaml"), wall_time, {
                 "output_dir": ParameterValue(LaunchConfiguration("output_dir"),
                                              value_type=str)}]),
    ])
