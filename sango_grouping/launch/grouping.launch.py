"""ros2 launch sango_grouping grouping.launch.py [namespace:=]"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "namespace", default_value="", description="namespace of the graph"
            ),
            Node(
                package="sango_grouping",
                executable="grouping_node",
                name="grouping_node",
                namespace=LaunchConfiguration("namespace"),
                output="screen",
                parameters=[
                    PathJoinSubstitution(
                        [FindPackageShare("sango_grouping"), "config", "grouping.yaml"]
                    )
                ],
            ),
        ]
    )
