# A typo in a layer key ('radus' for 'radius').
name: corpus
organs:
  - name: liver
    shape: "ellipsoid:a=0.06,b=0.04,c=0.03"
    layers:
      - {name: skin, radus: 0.006, density: 1060}
