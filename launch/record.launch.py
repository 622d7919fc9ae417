"""session_recorder alone: record a running graph (sim or hardware) to an MCAP bag directory.

    ros2 launch affordance_ros record.launch.py [output_dir:=recordings] [bag_name:=]
        [use_sim_time:=false] [log_level:=info]

Topics, exclusions, file splitting and compression: config/session_recorder.yaml.
bag_name '' = session_<YYYYmmdd-HHMMSS>. Use use_sim_time:=true next to sim_bridge.
"""

from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription

PACKAGE = "affordance_ros"


def config(name):
    return PathJoinSubstitution([FindPackageShare(PACKAGE), "config", name])


def generate_launch_description():
    def text(arg):
        return ParameterValue(LaunchConfiguration(arg), value_type=str)

    return LaunchDescription([
        DeclareLaunchArgument("output_dir", default_value="recordings",
                              description="the bag directory <output_dir>/<bag_name> is created"),
        DeclareLaunchArgument("bag_name", default_value="",
                              description="'' = session_<YYYYmmdd-HHMMSS>"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="true next to sim_bridge (log times = sim time)"),
        DeclareLaunchArgument("log_level", default_value="info",
                              description="log level of every node: debug, info, warn, error"),

        Node(package=PACKAGE, executable="session_recorder", name="session_recorder",
             output="screen", ros_arguments=["--log-level", LaunchConfiguration("log_level")],
             parameters=[config("session_recorder.yaml"), {
                 "use_sim_time": ParameterValue(LaunchConfiguration("use_sim_time"),
                                                value_type=bool),
                 "output_dir": text("output_dir"),
                 "bag_name": text("bag_name")}]),
    ])
