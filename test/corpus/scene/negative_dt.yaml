# A negative integrator step.
name: corpus
integrator: {dt: -1.0e-4}
organs:
  - name: liver
    shape: "sphere:r=0.05"
    precision: 0.01
