"""ros2 launch sango_sim sim.launch.py [scenario:=env-1] [rate_hz:=10.0] [namespace:=]"""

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
            DeclareLaunchArgument(
                "scenario", default_value="env-1", description="sango scenarios"
            ),
            DeclareLaunchArgument("rate_hz", default_value="10.0", description="steps per second"),
            Node(
                package="sango_sim",
                executable="sim_node",
                name="sim_node",
                namespace=LaunchConfiguration("namespace"),
                output="screen",
                parameters=[
                    PathJoinSubstitution([FindPackageShare("sango_sim"), "config", "sim.yaml"]),
                    {
                        "scenario": LaunchConfiguration("scenario"),
                        "rate_hz": LaunchConfiguration("rate_hz"),
                    },
                ],
            ),
        ]
    )
