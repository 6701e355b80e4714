"""ROS 2 launch file: biped_dynamics_node with a parameter file, and optionally the demo gait.

    ros2 launch launch_scripts/biped_dynamics.launch.py [demo:=true] [namespace:=/biped]
        [params_file:=config/node_params.yaml] [config_file:=config/small_biped.yaml]

The binaries are this repository's `target/release/` (cargo build --release), or set
`bin_dir:=`. Plain ExecuteProcess actions, so no ament package is needed.
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def generate_launch_description():
    bin_dir = LaunchConfiguration("bin_dir")
    namespace = LaunchConfiguration("namespace")
    params_file = LaunchConfiguration("params_file")
    config_file = LaunchConfiguration("config_file")
    return LaunchDescription([
        DeclareLaunchArgument("bin_dir", default_value=os.path.join(REPO, "target", "release")),
        DeclareLaunchArgument("namespace", default_value="/"),
        DeclareLaunchArgument("params_file", default_value=os.path.join(REPO, "config", "node_params.yaml")),
        DeclareLaunchArgument("config_file", default_value="", description="robot description; '' = thesis robot"),
        DeclareLaunchArgument("demo", default_value="false", description="also run the demo walking gait"),
        ExecuteProcess(
            name="biped_dynamics_node",
            cmd=[[bin_dir, "/biped_dynamics_node"], "--ros-args", "-r", ["__ns:=", namespace],
                 "--params-file", params_file, "-p", ["config_file:=", config_file]],
            output="screen",
        ),
        ExecuteProcess(
            name="biped_demo_gait",
            cmd=[[bin_dir, "/biped_demo_gait"], "--ros-args", "-r", ["__ns:=", namespace],
                 "-p", ["config_file:=", config_file], "-p", "echo:=true"],
            output="screen",
            condition=IfCondition(LaunchConfiguration("demo")),
        ),
    ])
