# Quality report of one organ's model (a closed boundary filled with layered particles by the
# reconstruction or the lattice fill), every figure measured on the final particles (a model loaded
# from a file carries the report saved with it). Published (latched) on ~reconstruction_reports for
# every organ built at start-up and after every successful ~reconstruct or ~boundary_mesh.
string organ                    # organ name
string boundary                 # description of the source boundary ("mesh ... (N triangles)")
LayerReport[] layers            # per layer, innermost first
uint32 particles                # [1] total particle count
float64 filled_fraction         # [1] sum of particle volumes / enclosed volume
uint32 coverage_samples         # [1] boundary sample points of the coverage figures
float64 coverage_max            # [m] largest distance from a boundary sample to the nearest surface
                                # of a particle of the outermost layer that has particles
float64 coverage_p95            # [m] 95th percentile of the same
float64 coverage_mean           # [m] mean of the same
float64 coverage_tolerance      # [m] the precision criterion (the skin radius unless configured)
bool precision_met              # coverage_max <= coverage_tolerance
uint32 uncovered_samples        # [1] boundary samples farther than coverage_tolerance from the skin
geometry_msgs/Point[] worst_gap_positions  # [m] where the precision is not met: up to 8 boundary
                                # samples, largest gap first, one per neighbourhood of 4 skin radii
                                # (empty when precision_met); in the model's frame. Not saved in
                                # .pom files: 0 / empty for a model loaded from one
float64[] worst_gaps            # [m] their gaps to the nearest skin particle's surface
uint32 edge_particles           # [1] skin particles smaller than the skin radius, added where a
                                # skin sphere cannot reach the boundary (sharp edges, thin parts)
uint32 outside                  # [1] particles whose centre is outside the boundary (0 for a good model)
uint32 protruding               # [1] particles whose sphere crosses the boundary by > 1 % of its radius
float64 max_depth               # [m] depth of the boundary's deepest inner point
float64 min_pair_ratio          # [1] smallest pair distance / its equilibrium distance r0 = R_i + R_j
                                # (overlap < 1; 2 when no pair is closer than 2 r0)
uint32 iterations               # [1] integrator steps of the reconstruction (0 for a lattice fill)
uint32 refinement_passes        # [1] precision-criterion passes run (0 for a lattice fill)
float64 seconds                 # [s] wall time of the fill and its measurement
