# Patient config of the publishing benchmark (node_bench.py): one organ of about 50k particles
# (a sphere of 10 cm radius filled on a lattice of 2.2 mm radius particles) on a plate driven by a
# live respiration signal.
name: bench_50k
duration: 1.0
gravity: [0, 0, 0]
integrator: {method: semi_implicit_euler, dt: 5.0e-4, max_substeps: 4}
respiration: {model: live}
organs:
  - name: big
    shape: "sphere:r=0.1,center=0;0;0.1"
    fill: lattice
    layers:
      - {name: skin, radius: 0.0022, density: 1060}
    links:
      mode: springs
      drag: 1.0e-3
      springs: {kd: 0.0, range: 1.5}
obstacles:
  - name: plate
    type: plane
    normal: [0, 0, 1]
    pose: {position: [0, 0, 0]}
    motion: {type: respiration, direction: [0, 0, 1], travel: 0.01}
