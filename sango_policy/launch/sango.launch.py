"""The whole SANGO graph: ros2 launch sango_policy sango.launch.py

Arguments: scenario:=env-1 grouping:=true policy:=ppo|greedy rate_hz:=10.0 namespace:=
(each node's other parameters come from <pkg>/config/*.yaml).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.substitutions import FindPackageShare

ARGS = {
    "namespace": ("", "namespace of the graph"),
    "scenario": ("env-1", "a name from `sango scenarios` (world and shipped model)"),
    "grouping": ("true", "SANGO with groups; false runs the without-grouping model"),
    "policy": ("ppo", "ppo (shipped model) or greedy (fallback without a model)"),
    "rate_hz": ("10.0", "simulator steps per second"),
}


def _include(package: str, launch_file: str, names: tuple[str, ...]) -> IncludeLaunchDescription:
    return IncludeLaunchDescription(
        PythonLaunchDescriptionSource(
            PathJoinSubstitution([FindPackageShare(package), "launch", launch_file])
        ),
        launch_arguments={n: LaunchConfiguration(n) for n in names}.items(),
    )


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            *(
                DeclareLaunchArgument(n, default_value=d, description=t)
                for n, (d, t) in ARGS.items()
            ),
            _include("sango_sim", "sim.launch.py", ("namespace", "scenario", "rate_hz")),
            _include("sango_grouping", "grouping.launch.py", ("namespace",)),
            _include(
                "sango_policy", "policy.launch.py", ("namespace", "scenario", "grouping", "policy")
            ),
        ]
    )
