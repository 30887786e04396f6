# valid_base with an add_particles event larger than max_particles.
name: corpus
duration: 0.01
max_particles: 1000
integrator: {method: semi_implicit_euler, dt: 2.0e-4}
organs:
  - name: liver
    shape: "ellipsoid:a=0.06,b=0.04,c=0.03"
    fill: lattice
    layers:
      - {name: skin, radius: 0.006, density: 1060}
events:
  - {type: add_particles, time: 0.005, organ: liver, where: [0, 0, 0], region_radius: 0.01, count: 5000}
