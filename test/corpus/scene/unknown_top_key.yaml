# A key nobody reads: it must be an error, not silently ignored.
name: corpus
duraton: 3.0
organs:
  - name: liver
    shape: "sphere:r=0.05"
    precision: 0.01
