# Metrics of one organ at the current time.
string name                     # organ name
geometry_msgs/Point centroid    # [m] mean particle position
float64 volume                  # [m^3] volume enclosed by the deformed surface
float64 rest_volume             # [m^3] the same at rest
float64 volume_ratio            # [1] volume / rest_volume
float64 kinetic_energy          # [J] sum of 1/2 m v^2 over the organ's particles
float64 max_displacement        # [m] largest particle displacement from rest
int32 broken_springs            # [1] springs broken since the last reset
int32 components                # [1] connected components of the link graph (1 = whole)
uint32 particles                # [1] number of particles
TrackedPoint[] tracked_points   # tracked points of the organ
