# LJ exponents with m <= n.
layers:
  - {name: skin, radius: 0.003, band_min: 0.003, lj: {m: 6, n: 6, e: 1.0e-4}}
