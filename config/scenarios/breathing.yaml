# An organ under a diaphragm driven by Lujan's respiration model (period 4 s, 15 mm travel,
# cos^4, inhale at t = 0): a spring-linked "liver" (an ellipsoid of semi-axes 6 x 4 x 3 cm)
# rests on the diaphragm (a plane from below) under a fixed upper wall; at exhale
# the diaphragm rises by 15 mm and squeezes it against the wall. A tracked point (a tumour centre)
# inside. After the first cycles the motion repeats cycle to cycle, and the tumour moves less than
# the diaphragm (test: BreathingIsPeriodicAndAttenuated).
name: breathing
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
    tracked_points:
      - {name: tumour, position: [0.01, 0, 0.02]}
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
