# An integrator step far beyond any stability limit (and the loader's range).
name: corpus
integrator: {method: semi_implicit_euler, dt: 0.5}
organs:
  - name: liver
    shape: "sphere:r=0.05"
    precision: 0.01
