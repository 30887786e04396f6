# Patient config of node_inputs.test (patient frame, metres; scene format, docs/anim.md):
#  - blob: a sphere of 2 cm radius (a nucleus and a skin layer), for ~add_particles and
#    ~remove_particles;
#  - two boxes far from it (nothing touches them), driven from outside: `tracked` follows a tf
#    frame (~follow_tf), `probe` is placed by ~obstacle_poses.
name: node_inputs
duration: 1.0
gravity: [0, 0, 0]
integrator: {method: semi_implicit_euler, dt: 5.0e-4, max_substeps: 16}
organs:
  - name: blob
    shape: "sphere:r=0.02"
    fill: lattice
    layers:
      - {name: nucleus, radius: 0.003, band_min: 0.006, density: 1060}
      - {name: skin, radius: 0.002, density: 1060}
    links:
      mode: springs
      drag: 2.0e-2
      springs: {kd: 0.0, range: 1.5}
obstacles:
  - name: tracked
    type: box
    half_extents: [0.01, 0.02, 0.005]
    pose: {position: [0.5, 0, 0]}
  - name: probe
    type: box
    half_extents: [0.015, 0.005, 0.01]
    pose: {position: [-0.5, 0, 0]}
