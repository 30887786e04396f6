# Every planning target. Published on ~targets (the current state) and on ~targets_predicted
# (the same targets `horizon` seconds ahead of the current state).
Header header                     # stamp: ROS time of the state (current, or predicted); frame_id: patient frame
float64 horizon                   # [s] prediction horizon: 0 on ~targets, ~prediction_horizon on ~targets_predicted
TargetState[] targets             # one per target, in config order
