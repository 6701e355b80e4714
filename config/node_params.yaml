# ROS 2 parameter file for biped_dynamics_node (the format `--params-file` and
# `ros2 run … --ros-args --params-file` read). `/**` matches the node under any name.
/**:
  ros__parameters:
    config_file: ""            # robot description YAML; "" = the embedded thesis robot
    description_source: auto   # auto | topic (the URDF on robot_description, e.g. robot_state_publisher's)
    axis_convention: ""        # chained; "" = the description's (the thesis convention is the CLI's: biped fk --convention thesis)
    stance_side: auto          # left | right | auto (the lower foot)
    pivot: foot_centre         # foot_centre | ankle | toe
    base_frame: pelvis         # name of the root frame (TF, link_poses, markers)
    frame_prefix: ""           # e.g. "robot1/" for several robots in one TF tree
    publish_tf: true
    use_imu: false             # true: base orientation from sensor_msgs/Imu on `imu`; CoM and pendulum in footprint_frame
    imu_frame: ""              # the link the IMU is fixed to; "" = the root link
    footprint_frame: base_footprint  # REP-120's gravity-aligned frame on the floor between the feet
    footprint_heading: base    # base (REP-120: the base's yaw) | world (the IMU world's east)
