# breathing.yaml with a planning target: a spherical tumour zone (radius 10 mm) inside the
# spring-linked "liver" that the Lujan-driven diaphragm (period 4 s, 15 mm travel, cos^4, inhale
# at t = 0) squeezes against the upper wall. `targets` declares the zone (GTV) and the tracked
# tumour centre (GTV_centre) as targets: `organ_tool envelope` and the node's ~targets and
# ~compute_motion_envelope use them (docs/planning.md).
name: tumour
duration: 12.0
gravity: [0, 0, -9.81]
integrator: {method: semi_implicit_euler, dt: 2.0e-4, max_substeps: 16}
respiration: {model: lujan, period: 4.0, amplitude: 1.0, n: 2, phi: 0.0}
output: {interval: 0.05}
organs:
  - name: liver
    shape: "ellipsoid:a=0.06,b=0.04,c=0.03,center=0;0;0.0155"
    layers:
      - {name: skin, radius: 0.004, density: 1060, lj: {m: 12, n: 6, e: 4.0e-5}}
    links:
      mode: springs
      drag: 2.0e-2
      springs: {kd: 0.0, range: 1.5}
    zones:
      - {name: tumour, shape: "sphere:r=0.01,center=0.01;0;0.02"}
    tracked_points:
      - {name: tumour_centre, position: [0.01, 0, 0.02]}
targets:
  - {name: GTV, organ: liver, zone: tumour}
  - {name: GTV_centre, organ: liver, tracked_points: [tumour_centre]}
obstacles:
  - name: diaphragm
    type: plane
    normal: [0, 0, 1]
    friction: 0.3
    pose: {position: [0, 0, 0.0]}
    motion: {type: respiration, direction: [0, 0, -1], travel: 0.015}
  - name: wall
    type: plane
    normal: [0, 0, -1]
    pose: {position: [0, 0, 0.0465]}
    friction: 0.3
