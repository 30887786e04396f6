# Every organ's current surface. Published on ~surfaces.
Header header               # stamp: ROS time of the simulation state; frame_id: patient frame
float64 sim_time            # [s] simulated time of the state (since start or last ~reset)
OrganSurface[] surfaces     # one per organ that has a model
