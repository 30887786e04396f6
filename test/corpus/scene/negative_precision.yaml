# A negative precision.
name: corpus
organs:
  - {name: liver, shape: "sphere:r=0.05", precision: -0.01}
