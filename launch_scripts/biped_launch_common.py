"""The commands `biped_dynamics.launch.py` runs, as plain argv lists, so that they can be
run and tested without ROS 2 launch installed (tests/ros/test_launch_scripts.py)."""

import os

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULTS = {
    "bin_dir": os.path.join(REPO, "target", "release"),
    "namespace": "/",
    "params_file": os.path.join(REPO, "config", "node_params.yaml"),
    "config_file": "",
    "demo": "false",
}


def commands(bin_dir=DEFAULTS["bin_dir"], namespace="/", params_file=DEFAULTS["params_file"], config_file="",
             demo="false"):
    """[(name, argv)] for the node and, with demo true, the demo gait."""
    node = [os.path.join(bin_dir, "biped_dynamics_node"), "--ros-args", "-r", f"__ns:={namespace}",
            "--params-file", params_file]
    gait = [os.path.join(bin_dir, "biped_demo_gait"), "--ros-args", "-r", f"__ns:={namespace}", "-p", "echo:=true"]
    if config_file:
        node += ["-p", f"config_file:={config_file}"]
        gait += ["-p", f"config_file:={config_file}"]
    out = [("biped_dynamics_node", node)]
    if str(demo).lower() in ("true", "1", "yes"):
        out.append(("biped_demo_gait", gait))
    return out
