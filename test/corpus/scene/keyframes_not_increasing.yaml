# Keyframe times that go backwards.
name: corpus
organs:
  - {name: liver, shape: "sphere:r=0.05", precision: 0.01}
obstacles:
  - name: paddle
    type: sphere
    radius: 0.02
    motion:
      type: keyframes
      keyframes:
        - {time: 0.0, position: [0, 0, 0.1]}
        - {time: 1.0, position: [0, 0, 0.08]}
        - {time: 0.5, position: [0, 0, 0.06]}
