# Anisotropic / heterogeneous organ (the paper's Fig. 6 left): a spring-linked slab whose left half
# (x < 0) is 8 times softer than its right half (spring ks 7.5 vs 60 N/m), resting on a floor under
# its own weight: the same load per volume everywhere. The soft zone's top sinks clearly more than
# the stiff zone's (test: AnisotropicZonesDeformDifferently).
name: anisotropic
duration: 0.3
gravity: [0, 0, -9.81]
integrator: {method: semi_implicit_euler, dt: 1.0e-4, max_substeps: 16}
output: {interval: 0.01}
organs:
  - name: slab
    shape: "box:x=0.12,y=0.03,z=0.04,center=0;0;0.02"
    layers:
      - {name: skin, radius: 0.0025, density: 1060}
    links:
      mode: springs
      drag: 5.0e-3
      springs: {ks: 60.0, kd: 0.0, range: 1.5}
    zones:
      - name: soft
        shape: "box:x=0.12,y=0.1,z=0.1,center=-0.06;0;0.02"
        ks: 7.5
    tracked_points:
      - {name: soft_top, position: [-0.04, 0, 0.0375]}
      - {name: soft_bottom, position: [-0.04, 0, 0.0025]}
      - {name: stiff_top, position: [0.04, 0, 0.0375]}
      - {name: stiff_bottom, position: [0.04, 0, 0.0025]}
obstacles:
  - {name: floor, type: plane, normal: [0, 0, 1], friction: 1.0}
