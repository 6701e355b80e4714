# ROS 2 parameter file for biped_dynamics_node (the format `--params-file` and
# `ros2 run … --ros-args --params-file` read). `/**` matches the node under any name.
/**:
  ros__parameters:
    config_file: ""            # robot description YAML; "" = the embedded thesis robot
    axis_convention: ""        # thesis | chained; "" = the description's (default chained)
    stance_side: auto          # left | right | auto (the lower foot)
    pivot: foot_centre         # foot_centre | ankle | toe
    base_frame: pelvis         # name of the root frame (TF, link_poses, markers)
    frame_prefix: ""           # e.g. "robot1/" for several robots in one TF tree
    publish_tf: true
