# An infinite particle radius.
name: corpus
organs:
  - name: liver
    shape: "sphere:r=0.05"
    layers:
      - {name: skin, radius: .inf, density: 1060}
