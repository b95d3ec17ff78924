"""ros2 launch sango_policy policy.launch.py [scenario:=env-1] [grouping:=true] [policy:=ppo]"""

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
                "scenario", default_value="env-1", description="picks the model"
            ),
            DeclareLaunchArgument("grouping", default_value="true", description="SANGO groups"),
            DeclareLaunchArgument("policy", default_value="ppo", description="ppo or greedy"),
            Node(
                package="sango_policy",
                executable="policy_node",
                name="policy_node",
                namespace=LaunchConfiguration("namespace"),
                output="screen",
                parameters=[
                    PathJoinSubstitution(
                        [FindPackageShare("sango_policy"), "config", "policy.yaml"]
                    ),
                    {
                        "scenario": LaunchConfiguration("scenario"),
                        "grouping": LaunchConfiguration("grouping"),
                        "policy": LaunchConfiguration("policy"),
                    },
                ],
            ),
        ]
    )
