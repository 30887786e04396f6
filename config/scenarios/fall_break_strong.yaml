# fall_break.yaml with strong cohesion (e = 1e-4 J, 20 times fall_break.yaml): the object hits the same obstacle and stays
# in one piece (test: FallBreakStrongStaysWhole).
name: fall_break_strong
duration: 0.35
gravity: [0, 0, -9.81]
integrator: {method: semi_implicit_euler, dt: 5.0e-5, max_substeps: 16}
output: {interval: 0.01}
organs:
  - name: block
    shape: "box:x=0.04,y=0.04,z=0.02,center=0;0;0.1"
    layers:
      - {name: skin, radius: 0.0025, density: 1060, lj: {m: 12, n: 6, e: 1.0e-4}}
    relax_steps: 200
    # No edge particles (docs/recon.md): the box's edges and corners would take 39 lighter ones,
    # with which the weak block breaks into 2 parts under xpbd (xpbd_test), not 3 or more
    edge_radius_ratio: 1.0
    velocity: [0, 0, -1.0]
    links: {mode: lj, drag: 1.0e-3, lj: {cutoff: 1.6}}
    surface: {implicit: true}
obstacles:
  - {name: floor, type: plane, normal: [0, 0, 1], restitution: 0.3, friction: 0.1}
  - name: wedge
    type: capsule
    radius: 0.008
    length: 0.2
    pose: {position: [0, 0, 0.008], rpy: [1.5707963267948966, 0, 0]}
