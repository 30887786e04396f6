# The paper's Fig. 7: a particle object pressed from above. A soft LJ ball (r = 3 cm, particles of
# R = 3 mm, 545 in its lattice fill) lies on a fixed floor; a rigid plate comes down by 1.5 cm (a
# quarter of the diameter) and holds. With LJ links the particles slide along each other and cannot
# overlap: the volume stays within a few percent (test: scenarios_test PressKeepsVolume).
name: press
duration: 0.6
gravity: [0, 0, 0]
integrator: {method: semi_implicit_euler, dt: 1.0e-4, max_substeps: 16}
output: {interval: 0.01}
organs:
  - name: ball
    shape: "sphere:r=0.03,center=0;0;0.03"
    # The fcc lattice, not the default layered fill: the layered fill's random packing compacts
    # under the plate (volume ratio down to 0.855 with 500 relaxation steps; 0.970-0.981 over
    # seeds 2-6 with 10 000), where the lattice keeps 0.990-0.996 (seeds 1-6; bound 0.97).
    fill: lattice
    layers:
      - {name: skin, radius: 0.003, density: 1060, lj: {m: 12, n: 6, e: 1.5e-5}}
    relax_steps: 500
    links: {mode: lj, drag: 5.0e-3, lj: {cutoff: 1.8}}
    surface: {k: 4, implicit: false}
obstacles:
  - {name: floor, type: plane, normal: [0, 0, 1], friction: 0.2}
  - name: plate
    type: box
    half_extents: [0.06, 0.06, 0.005]
    pose: {position: [0, 0, 0.0655]}
    friction: 0.2
    motion:
      type: keyframes
      interpolation: cubic
      keyframes:
        - {time: 0.0, position: [0, 0, 0.0655]}
        - {time: 0.3, position: [0, 0, 0.0505]}
        - {time: 0.6, position: [0, 0, 0.0505]}
