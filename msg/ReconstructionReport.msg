# Quality report of one reconstruction (filling a closed boundary with layered particles).
string organ                    # organ name
string boundary                 # description of the source boundary ("mesh ... (N triangles)")
LayerReport[] layers            # per layer, innermost first
uint32 particles                # [1] total particle count
float64 filled_fraction         # [1] sum of particle volumes / enclosed volume
float64 coverage_max            # [m] largest distance from a boundary sample to the nearest skin particle's surface
float64 coverage_p95            # [m] 95th percentile of the same
uint32 outside                  # [1] particles outside the boundary (0 for a good model)
float64 min_pair_ratio          # [1] smallest pair distance / its equilibrium distance r0 (overlap < 1)
uint32 iterations               # [1] fill iterations
float64 seconds                 # [s] wall time of the reconstruction
