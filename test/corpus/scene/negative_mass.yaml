# A negative particle mass.
name: corpus
organs:
  - name: liver
    shape: "ellipsoid:a=0.06,b=0.04,c=0.03"
    layers:
      - {name: skin, radius: 0.006, mass: -0.001}
