# Two organs with the same name.
name: corpus
organs:
  - {name: liver, shape: "sphere:r=0.05", precision: 0.01}
  - {name: liver, shape: "sphere:r=0.04", precision: 0.01}
