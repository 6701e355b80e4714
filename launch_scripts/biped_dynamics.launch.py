"""ROS 2 launch file: biped_dynamics_node with a parameter file, and optionally the demo gait.

    ros2 launch biped_dynamics biped_dynamics.launch.py [demo:=true] [namespace:=/biped]
        [params_file:=FILE.yaml] [config_file:=ROBOT.yaml|ROBOT.urdf] [respawn:=true]
        [use_sim_time:=true] [bin_dir:=DIR] [tf_owner:=biped|robot_state_publisher]
        [description_source:=auto|topic]
        [enclave:=/biped/biped_dynamics_node] [demo_enclave:=/biped/biped_demo_gait]
    ros2 launch launch_scripts/biped_dynamics.launch.py ...      (by path, in a clone)

`ros2 launch ... --show-args` lists every argument with its description. Installed by
colcon (this file in <prefix>/share/biped_dynamics/launch_scripts/), it runs the package's
executables and reads config/ from the package's share folder. Started by path from a
clone, it runs the clone's `target/release/` binaries (cargo build --release) and reads the
clone's config/. `bin_dir:=` runs the binaries of that folder instead, in either case.

SROS2: with ROS_SECURITY_ENABLE=true and ROS_SECURITY_KEYSTORE set in the environment,
`enclave:=` / `demo_enclave:=` give each program its enclave (`--enclave`), and
`bin_dir:=target/security` the binaries built with `--features security`
(docs/security.md).
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "biped_dynamics"
# The folder holding launch_scripts/ and config/: the package's share folder when installed,
# the clone when started by path.
HOME = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))


def _installed_share():
    """The package's share folder if this file is the installed package's, else None."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return None
    try:
        share = get_package_share_directory(PACKAGE)
    except (PackageNotFoundError, ValueError):
        return None
    return share if os.path.realpath(share) == HOME else None


INSTALLED = _installed_share() is not None

# name, default, description
ARGUMENTS = [
    ("namespace", "/biped",
     "ROS namespace of the node and of the demo gait: topics are <namespace>/joint_states, <namespace>/com, ...; "
     "services <namespace>/biped_dynamics_node/..."),
    ("params_file", os.path.join(HOME, "config", "node_params.yaml"),
     "ROS parameter file for the node (the usual '/**: ros__parameters:' format)"),
    ("config_file", "",
     "robot description YAML for the node and the demo gait; empty = the embedded thesis robot"),
    ("urdf_file", "",
     "URDF of the robot: its text becomes the node's robot_description parameter (as robot_state_publisher's "
     "launch files pass it) and wins over config_file for the node; the demo gait drives only the thesis/YAML "
     "robots"),
    ("tf_owner", "biped",
     "who publishes TF and robot_description: biped = this node (/tf, /tf_static, robot_description); "
     "robot_state_publisher = a robot_state_publisher already running for this robot owns them, so the node "
     "publishes neither (publish_tf:=false, publish_robot_description:=false)"),
    ("description_source", "auto",
     "where the node's robot comes from: auto = urdf_file, config_file or the params file's, else the thesis robot; "
     "topic = the URDF on <namespace>/robot_description (robot_state_publisher's), waited for and rebuilt on a "
     "change; give neither urdf_file nor config_file then (docs/robot_description.md)"),
    ("demo", "false",
     "true: also run biped_demo_gait, which publishes a walking motion on <namespace>/joint_states and prints "
     "what the node computes from it"),
    ("respawn", "false",
     "true: restart the node whenever it exits (e.g. after its DDS watchdog stopped it), as a supervisor would"),
    ("respawn_delay", "1.0", "seconds to wait before a respawn"),
    ("use_sim_time", "false", "true: stamp with /clock (rosgraph_msgs/Clock) instead of the system clock"),
    ("bin_dir", "" if INSTALLED else os.path.join(HOME, "target", "release"),
     "folder holding the biped_dynamics_node and biped_demo_gait binaries (cargo build --release); empty: the "
     "installed package's executables (as `ros2 run biped_dynamics ...` finds them); target/security for the "
     "SROS2 build"),
    ("enclave", "",
     "SROS2 enclave of the node (--enclave), e.g. /biped/biped_dynamics_node; used when ROS_SECURITY_ENABLE=true "
     "(with ROS_SECURITY_KEYSTORE); empty = rcl's default, unless ROS_SECURITY_ENCLAVE_OVERRIDE is set"),
    ("demo_enclave", "",
     "SROS2 enclave of the demo gait (--enclave); empty = the node's enclave argument"),
]


def _true(text):
    return text.strip().lower() in ("true", "1", "yes", "on")


def _executable(bin_dir, name):
    """launch_ros's Node arguments for one of our programs: by package, or by path."""
    if bin_dir:
        return {"executable": os.path.join(bin_dir, name)}
    return {"package": PACKAGE, "executable": name}


def _enclave(name):
    return ["--enclave", name.strip()] if name.strip() else []


def launch_setup(context):
    v = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    common = {"use_sim_time": _true(v["use_sim_time"])}
    if v["config_file"]:
        common["config_file"] = v["config_file"]
    node_params = dict(common)
    if v["urdf_file"]:
        with open(v["urdf_file"], encoding="utf-8") as f:
            node_params["robot_description"] = f.read()
        node_params.pop("config_file", None)
    source = v["description_source"].strip()
    if source != "auto":
        node_params["description_source"] = source
    owner = v["tf_owner"].strip()
    if owner not in ("biped", "robot_state_publisher"):
        raise ValueError(f"launch argument 'tf_owner': expected biped or robot_state_publisher, got '{owner}'")
    if owner == "robot_state_publisher":
        # Last in the list, so it wins over the parameter file.
        node_params["publish_tf"] = False
        node_params["publish_robot_description"] = False
    actions = [
        Node(
            **_executable(v["bin_dir"], "biped_dynamics_node"),
            name="biped_dynamics_node",
            namespace=v["namespace"],
            parameters=[v["params_file"], node_params],
            respawn=_true(v["respawn"]),
            respawn_delay=float(v["respawn_delay"]),
            ros_arguments=_enclave(v["enclave"]),
            output="screen",
        )
    ]
    if _true(v["demo"]):
        actions.append(
            Node(
                **_executable(v["bin_dir"], "biped_demo_gait"),
                name="biped_demo_gait",
                namespace=v["namespace"],
                parameters=[dict(common, echo=True)],
                ros_arguments=_enclave(v["demo_enclave"] or v["enclave"]),
                output="screen",
            )
        )
    return actions


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text) for name, default, text in ARGUMENTS]
        + [OpaqueFunction(function=launch_setup)]
    )
