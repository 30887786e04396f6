# Patient config of the node's corpus and BUSY rostests (node_corpus.test, node_busy.test):
# small (about 30 particles in all, under the max_particles = 50 of one of the nodes under test)
# so that several nodes run side by side cheaply.
#  - blob: the organ every bad input is sent to (a sphere of 2 cm at z = 0.25 m);
#  - kidney: an organ that must keep being published while blob is being reconstructed;
#  - plate: a static plane far below both, posed from outside by the ~obstacle_poses tests.
name: node_corpus
duration: 1.0
gravity: [0, 0, 0]
integrator: {method: semi_implicit_euler, dt: 1.0e-3, max_substeps: 16}
respiration: {model: live}
organs:
  - name: blob
    shape: "sphere:r=0.02,center=0;0;0.25"
    # The layered reconstruction: the service's requests for blob go through the fill whose
    # estimate, wall-time bound and validity rules the corpus and reliability tests check.
    fill: reconstruct
    layers:
      - {name: skin, radius: 0.006, density: 1060}
    links:
      mode: springs
      drag: 2.0e-2
      springs: {kd: 0.0, range: 1.5}
  - name: kidney
    shape: "sphere:r=0.015,center=0.1;0;0.25"
    fill: lattice
    layers:
      - {name: skin, radius: 0.006, density: 1060}
    links:
      mode: springs
      drag: 2.0e-2
      springs: {kd: 0.0, range: 1.5}
obstacles:
  - name: plate
    type: plane
    normal: [0, 0, 1]
    pose: {position: [0, 0, -0.2]}
