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
from launch.substitutions import LaunchConfiguration

from affordance_ros.launch_support import argument_value, graph_arguments, graph_nodes, node
from launch import LaunchDescription


def generate_launch_description():
    wall_time = {"use_sim_time": False}  # no /clock on hardware
    return LaunchDescription([
        DeclareLaunchArgument("operator_mode", default_value="true",
                              description="explorer waits for an operator-placed object"),
        DeclareLaunchArgument("standin", default_value="false",
                              description="start standin_driver in place of the drivers"),
        *graph_arguments(),

        node("standin_driver", condition=IfCondition(LaunchConfiguration("standin"))),
        *graph_nodes(wall_time, operator_mode=argument_value("operator_mode", bool)),
    ])
