# The whole body's centroidal momentum (Orin & Goswami 2013), in the frame `com` is
# published in (header.frame_id): the root link's frame without an IMU, the gravity-aligned
# footprint frame with one.
#
# Without an IMU the root is taken at rest: the momentum relative to the root (Pinocchio's
# computeCentroidalMomentum with the root fixed). With an IMU the base's measured angular
# velocity counts and the stance foot is at rest (as for com_velocity): the momentum over
# the ground.
std_msgs/Header header
# kg*m/s: the total mass times the CoM velocity
geometry_msgs/Vector3 linear
# kg*m^2/s: about the whole-body centre of mass (root link included)
geometry_msgs/Vector3 angular
