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

from affordance_ros.launch_support import (
    argument_value,
    config,
    graph_arguments,
    graph_nodes,
    node,
)
from launch import LaunchDescription


def generate_launch_description():
    sim_time = {"use_sim_time": argument_value("use_sim_time", bool)}
    return LaunchDescription([
        DeclareLaunchArgument("use_sim_time", default_value="true",
                              description="nodes follow sim_bridge's /clock"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0",
                              description="sim pace: 1 = wall clock, 0 = as fast as possible"),
        *graph_arguments(),

        node("sim_bridge", {"sim_config_file": config("sim_cell.yaml"),
                            "real_time_factor": argument_value("real_time_factor", float)}),
        *graph_nodes(sim_time, operator_mode=False),
    ])
