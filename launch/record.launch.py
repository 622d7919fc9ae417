"""session_recorder alone: record a running graph (sim or hardware) to an MCAP bag directory.

    ros2 launch affordance_ros record.launch.py [output_dir:=recordings] [bag_name:=]
        [use_sim_time:=false] [log_level:=info]

Topics, exclusions, file splitting and compression: config/session_recorder.yaml.
bag_name '' = session_<YYYYmmdd-HHMMSS>. Use use_sim_time:=true next to sim_bridge.
"""

from launch.actions import DeclareLaunchArgument

from affordance_ros.launch_support import argument_value, log_level_argument, node
from launch import LaunchDescription


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("output_dir", default_value="recordings",
                              description="the bag directory <output_dir>/<bag_name> is created"),
        DeclareLaunchArgument("bag_name", default_value="",
                              description="'' = session_<YYYYmmdd-HHMMSS>"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="true next to sim_bridge (log times = sim time)"),
        log_level_argument(),

        node("session_recorder", {"use_sim_time": argument_value("use_sim_time", bool),
                                  "output_dir": argument_value("output_dir", str),
                                  "bag_name": argument_value("bag_name", str)}),
    ])
