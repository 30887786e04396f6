# One sample of a breathing surrogate signal (e.g. an external marker block, a spirometer, a
# surface camera), fed live to the respiration driver. Subscribed on ~respiration_signal.
Header header          # stamp: acquisition time of the sample (ROS time); frame_id unused
float64 amplitude      # [driver units, normally 1 = full inhale, 0 = exhale]; finite
bool has_phase         # true when `phase` carries a value
float64 phase          # [cycles] breathing phase in [0, 1), 0 = end of exhale; used only if has_phase
