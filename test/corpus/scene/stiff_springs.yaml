# valid_base with springs of ks = 1e9 N/m: 2 sqrt(m / k) is far below dt even with 16 sub-steps.
name: corpus
duration: 0.01
integrator: {method: semi_implicit_euler, dt: 2.0e-4}
organs:
  - name: liver
    shape: "ellipsoid:a=0.06,b=0.04,c=0.03"
    fill: lattice
    layers:
      - {name: skin, radius: 0.006, density: 1060}
    links: {mode: springs, springs: {ks: 1.0e9}}
