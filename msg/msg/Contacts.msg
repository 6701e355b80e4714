# Which feet touch the ground, per JointState, in the frame `com` is published in
# (header.frame_id): the root link's frame without an IMU, the gravity-aligned footprint
# frame with one.
#
# With foot force/torque sensors (source "force"), a foot is in contact while the normal
# force (the ground's force on it along "up": the footprint's z with an IMU, the root's z
# without) is above the on-threshold, and leaves contact once it falls below the
# off-threshold (hysteresis). Without sensors (source "kinematics"), the lower foot is in
# contact, and the other too when its height is within the height band of it.
std_msgs/Header header
bool left_in_contact
bool right_in_contact
float64 left_normal_force    # N; NaN when the source is kinematics
float64 right_normal_force
string source                # "force" or "kinematics"
string zmp_source            # "force" (measured foot wrenches) or "model" (centroidal momentum rate)
