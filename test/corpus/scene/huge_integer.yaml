# An integer that does not fit.
name: corpus
integrator: {max_substeps: 99999999999999999999}
organs:
  - {name: liver, shape: "sphere:r=0.05", precision: 0.01}
