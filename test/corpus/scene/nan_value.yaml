# NaN in a numeric field.
name: corpus
gravity: [0, .nan, -9.81]
organs:
  - name: liver
    shape: "sphere:r=0.05"
    precision: 0.01
