"""The whole SANGO graph: ros2 launch sango_bringup sango.launch.py [arg:=value ...]

Nodes, parameter files and arguments come from share/sango_bringup/graph.yaml, the file the
Python launcher (sango_tools.ros_graph) reads too. Arguments: namespace, scenario, grouping,
policy, rate_hz, rviz (true starts rviz2 with rviz/sango.rviz).
"""

import os

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory("sango_bringup")
    with open(os.path.join(share, "graph.yaml")) as f:
        graph = yaml.safe_load(f)
    actions = [
        DeclareLaunchArgument(name, default_value=str(a["default"]), description=a["doc"])
        for name, a in graph["arguments"].items()
    ]
    for node in graph["nodes"]:
        actions.append(
            Node(
                package=node["package"],
                executable=node["executable"],
                name=node["name"],
                namespace=LaunchConfiguration("namespace"),
                output="screen",
                parameters=[
                    os.path.join(share, "params", node["params"]),
                    {arg: LaunchConfiguration(arg) for arg in node["args"]},
                ],
            )
        )
    actions.append(
        Node(
            package="rviz2",
            executable="rviz2",
            arguments=["-d", os.path.join(share, "rviz", "sango.rviz")],
            condition=IfCondition(LaunchConfiguration("rviz")),
        )
    )
    return LaunchDescription(actions)
