# One planning target (a zone with a surface, or a set of tracked points) of the patient model.
string name                       # target name as in the patient config's `targets:` block
string organ                      # organ that carries the target
time stamp                        # ROS time of the simulated state this target reflects
float64 sim_time                  # [s] simulated time of that state
geometry_msgs/Point centroid      # [m] volume centroid (surface targets) or mean of the points
geometry_msgs/Vector3 velocity    # [m/s] centroid velocity
float64 volume                    # [m^3] enclosed volume of the deformed surface; 0 for point targets
bool has_surface                  # true when `surface` carries the deformed target surface
shape_msgs/Mesh surface           # [m] deformed closed surface, vertices in the header's frame
float64 respiration_amplitude     # [driver units] respiration amplitude of that state
float64 respiration_phase         # [cycles] respiration phase in [0, 1), 0 = end-exhale
