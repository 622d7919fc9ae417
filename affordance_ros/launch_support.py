"""What the launch files (launch/*.launch.py) share: this package's nodes as a graph starts
them, and the launch arguments of the two variants of the graph (sim_cell, hardware).

Imported only by the launch files: `launch` and `launch_ros` come with `ros2 launch`.
"""

from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = "affordance_ros"

# The nodes between the cell's topics (sim_bridge, the drivers or standin_driver) and the
# explorer, which take nothing but their config file and the clock.
PIPELINE = ("tactile_preprocessor", "range_features", "motion_controller",
            "primitive_discovery", "affordance_learner")


def config(name):
    """config/<name> in this package's share directory."""
    return PathJoinSubstitution([FindPackageShare(PACKAGE), "config", name])


def argument_value(name, value_type):
    """The launch argument `name` as a parameter value of `value_type` (arguments are text)."""
    return ParameterValue(LaunchConfiguration(name), value_type=value_type)


def node(executable, *parameters, **kwargs):
    """A node of this package named after its executable: config/<executable>.yaml with
    `parameters` over it, at the log level of the launch argument log_level."""
    return Node(package=PACKAGE, executable=executable, name=executable, output="screen",
                ros_arguments=["--log-level", LaunchConfiguration("log_level")],
                parameters=[config(f"{executable}.yaml"), *parameters], **kwargs)


def log_level_argument():
    return DeclareLaunchArgument("log_level", default_value="info",
                                 description="log level of every node: debug, info, warn, error")


def graph_arguments():
    """The launch arguments sim_cell and hardware share (graph_nodes reads them)."""
    return [
        DeclareLaunchArgument("record", default_value="false",
                              description="also start session_recorder (MCAP bag)"),
        DeclareLaunchArgument("output_dir", default_value="recordings",
                              description="session_recorder output folder"),
        DeclareLaunchArgument("explorer_run", default_value="phase1",
                              description="explorer stages: phase1 | phase2 | check | all, "
                              "comma-separated; idle = the cell waits for your goals"),
        log_level_argument(),
    ]


def graph_nodes(clock, operator_mode):
    """The graph after the source of the cell's topics: the pipeline, the explorer and, with
    record:=true, session_recorder. `clock`: the use_sim_time parameter of every one of them;
    `operator_mode`: the explorer's parameter."""
    return [
        *(node(executable, clock) for executable in PIPELINE),
        node("explorer", clock,
             {"operator_mode": operator_mode, "run": LaunchConfiguration("explorer_run")}),
        node("session_recorder", clock, {"output_dir": argument_value("output_dir", str)},
             condition=IfCondition(LaunchConfiguration("record"))),
    ]
