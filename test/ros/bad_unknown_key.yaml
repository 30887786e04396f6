# A deliberately broken patient config: "stifness" is not a key (the node must refuse it, naming it).
#  - blob: a sphere of 3 cm radius at z = 0.25 m, away from everything else (the tests send
#    ~reconstruct a sphere mesh for it);
#  - liver: an ellipsoid resting on a plate (the "diaphragm") that a live respiration signal drives:
#    amplitude 1 (inhale) raises the plate by 10 mm and pushes the liver up.
name: sphere_demo
duration: 1.0
gravity: [0, 0, 0]
integrator: {method: semi_implicit_euler, dt: 5.0e-4, max_substeps: 16}
respiration: {model: live}
organs:
  - name: blob
    shape: "sphere:r=0.03,center=0;0;0.25"
    fill: lattice
    layers:
      - {name: skin, radius: 0.005, density: 1060}
    links:
      mode: springs
      drag: 2.0e-2
      springs: {kd: 0.0, range: 1.5, stifness: 100}
  - name: liver
    shape: "ellipsoid:a=0.05,b=0.035,c=0.025,center=0;0;0.0255"
    fill: lattice
    layers:
      - {name: skin, radius: 0.005, density: 1060}
    links:
      mode: springs
      drag: 2.0e-2
      springs: {kd: 0.0, range: 1.5, stifness: 100}
    tracked_points:
      - {name: tumour, position: [0.01, 0, 0.03]}
obstacles:
  - name: plate
    type: plane
    normal: [0, 0, 1]
    pose: {position: [0, 0, 0]}
    motion: {type: respiration, direction: [0, 0, 1], travel: 0.01}
