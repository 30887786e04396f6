# A 2-vector where [x, y, z] is expected.
name: corpus
gravity: [0, -9.81]
organs:
  - {name: liver, shape: "sphere:r=0.05", precision: 0.01}
