# How far the robot is from losing its balance, per JointState: the signed distance (m)
# of the capture point and of the zero-moment point to the boundary of the support
# polygon (published on `support_polygon`: the convex hull of the soles of the feet in
# contact), measured on the floor. Positive inside the polygon (how far the point may
# move before it leaves it), negative outside (how far out it is). A point foot's or two
# point feet's polygon has no inside: the margins are then minus the distance to it.
# NaN while the point is unknown (the capture point needs the CoM velocity; the ZMP the
# joint accelerations, from two consecutive samples with velocities).
# header.frame_id is the frame `com` is published in.
std_msgs/Header header
float64 capture_point_margin
float64 zmp_margin
