# Bands that overlap: layers would mix.
layers:
  - {name: nucleus, radius: 0.008, band_min: 0.010}
  - {name: skin, radius: 0.003, band_min: 0.003, band_max: 0.020}
