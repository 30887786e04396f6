# A named point carried by an organ (e.g. a tumour centre).
string name                     # tracked point name as in the patient config
geometry_msgs/Point position    # [m] current position in the enclosing header's frame
