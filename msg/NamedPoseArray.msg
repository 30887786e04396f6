# Stamped poses of obstacles driven from outside. Subscribed on ~obstacle_poses.
Header header               # stamp: time of the poses; frame_id: their frame (empty = patient frame)
NamedPose[] poses           # one entry per obstacle
