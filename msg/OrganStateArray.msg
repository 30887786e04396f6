# Every organ's metrics. Published on ~state.
Header header                   # stamp: ROS time of the simulation state; frame_id: patient frame
float64 sim_time                # [s] simulated time (since start or last ~reset)
float64 respiration_amplitude   # [driver units] current respiration amplitude
float64 respiration_phase       # [cycles] current respiration phase in [0, 1)
bool paused                     # true while the simulation is paused (~pause)
string[] reconstructing         # organs whose ~reconstruct (or ~boundary_mesh) is running now
time respiration_stamp          # stamp of the latest ~respiration_signal sample this state reflects (0 = none)
OrganState[] organs             # one per organ
