# The calibration scene (docs/calibration.md): a spring-linked "liver" (an ellipsoid of semi-axes
# 6 x 4 x 3 cm) with two stiffness zones (the lower half ks 8 N/m, the upper half 'upper' 4 N/m)
# between a Lujan-driven diaphragm (15 mm travel, period 2 s, inhale at t = 0) and a fixed upper
# wall, under gravity, with the xpbd solver at dt = 1/60 s: one 2 s cycle is 120 steps, which keeps
# a model evaluation of the calibration cheap. Its `calibration` block names the three parameters
# that `organ_tool calibrate` fits by default, with their bounds.
name: calibration
duration: 2.0
gravity: [0, 0, -9.81]
integrator: {method: xpbd, dt: 0.0166666666666667, substeps: 20}
respiration: {model: lujan, period: 2.0, amplitude: 1.0, n: 2, phi: 0.0}
output: {interval: 0.05}
organs:
  - name: liver
    shape: "ellipsoid:a=0.06,b=0.04,c=0.03,center=0;0;0.0155"
    # The fcc lattice, not the default layered fill: on the layered fill's spring network the fit
    # with landmark offsets (calibration_test) stops at ks 14.4, 1.86 N/m and travel 10.1 mm
    # (true 8, 4 N/m, 15 mm; RMS 2.22 mm against 0.85 mm at the truth).
    fill: lattice
    layers:
      - {name: skin, radius: 0.005, density: 1060}
    links:
      mode: springs
      drag: 2.0e-2
      springs: {ks: 8.0, kd: 0.0, range: 1.5}
    zones:
      - name: upper
        shape: "box:x=0.2,y=0.2,z=0.05,center=0;0;0.0405"
        ks: 4.0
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
calibration:
  params:
    organs.liver.stiffness: [1, 100]
    organs.liver.zones.upper.stiffness: [1, 100]
    obstacles.diaphragm.travel: [0.002, 0.04]
