# A string where a number is expected.
name: corpus
duration: three seconds
organs:
  - {name: liver, shape: "sphere:r=0.05", precision: 0.01}
