# An obstacle type that does not exist.
name: corpus
organs:
  - name: liver
    shape: "sphere:r=0.05"
    precision: 0.01
obstacles:
  - {name: table, type: cylinder, radius: 0.1}
