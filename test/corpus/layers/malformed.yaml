layers:
  - {name: skin, radius: 0.003, band_min: [0.003
