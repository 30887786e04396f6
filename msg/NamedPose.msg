# The pose of one named object (an obstacle driven from outside).
string name                 # obstacle name as in the patient config
geometry_msgs/Pose pose     # position [m] and unit quaternion, in the frame of the enclosing header
