# Units nobody knows.
name: corpus
organs:
  - {name: liver, mesh: liver.stl, units: inch, precision: 0.003}
