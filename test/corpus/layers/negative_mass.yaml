# A negative particle mass.
layers:
  - {name: skin, radius: 0.003, band_min: 0.003, mass: -1.0e-4}
