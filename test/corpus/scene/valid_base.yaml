# The valid base every scene_* corpus entry is a one-defect variant of (must load).
name: corpus
duration: 0.01
integrator: {method: semi_implicit_euler, dt: 2.0e-4}
organs:
  - name: liver
    shape: "ellipsoid:a=0.06,b=0.04,c=0.03"
    fill: lattice
    layers:
      - {name: skin, radius: 0.006, density: 1060}
