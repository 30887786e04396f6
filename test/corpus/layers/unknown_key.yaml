# A typo: 'radious'.
layers:
  - {name: skin, radious: 0.003, band_min: 0.003}
