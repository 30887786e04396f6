# An organ with two boundary sources.
name: corpus
organs:
  - {name: liver, shape: "sphere:r=0.05", mesh: liver.stl, precision: 0.01}
