# Lennard-Jones exponents with m <= n (the law would attract at short range).
name: corpus
organs:
  - name: liver
    shape: "ellipsoid:a=0.06,b=0.04,c=0.03"
    layers:
      - {name: skin, radius: 0.006, density: 1060, lj: {m: 6, n: 12, e: 1.0e-4}}
