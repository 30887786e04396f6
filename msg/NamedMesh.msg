# A stamped, named closed triangle mesh: the boundary of an organ to reconstruct from a topic.
# Subscribed on ~boundary_mesh (the same as calling ~reconstruct with `mesh` set).
Header header               # stamp: time of the mesh; frame_id: must be the patient frame (or empty)
string name                 # organ name as in the patient config
shape_msgs/Mesh mesh        # closed, outward oriented (counter-clockwise seen from outside) triangles
string units                # units of the vertex coordinates: "m" (default when empty), "cm" or "mm"
