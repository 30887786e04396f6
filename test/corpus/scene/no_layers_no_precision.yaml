# An organ with neither layers nor a precision: the particle size is unknown.
name: corpus
organs:
  - {name: liver, shape: "sphere:r=0.05"}
