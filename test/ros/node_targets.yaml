# node_targets.test: a spring-linked ball (radius 20 mm, particles of 4 mm) drifting at
# 10 mm/s in +x without gravity or obstacles: springs at rest length exert no force, so every
# particle, the tumour zone (a sphere of 8 mm at the origin) and the tracked points move by
# exactly v t. The targets' figures then have closed forms.
name: node_targets
duration: 1000.0
gravity: [0, 0, 0]
integrator: {method: semi_implicit_euler, dt: 2.0e-3}
organs:
  - name: ball
    shape: "sphere:r=0.02"
    layers:
      - {name: skin, radius: 0.004, density: 1060}
    links: {mode: springs, springs: {ks: 5.0}}
    velocity: [0.01, 0, 0]
    surface: {resolution: 0.001}
    zones:
      - {name: tumour, shape: "sphere:r=0.008"}
    tracked_points:
      - {name: p1, position: [0.004, 0, 0]}
      - {name: p2, position: [-0.004, 0.002, 0]}
targets:
  - {name: GTV, organ: ball, zone: tumour}
  - {name: marks, organ: ball, tracked_points: [p1, p2]}
