# The current (deformed) surface of one organ.
string name                 # organ name
shape_msgs/Mesh mesh        # closed triangle mesh [m], outward normals, in the enclosing header's frame
float64 volume              # [m^3] volume enclosed by `mesh`
float64 rest_volume         # [m^3] the same at rest
