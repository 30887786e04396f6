# An event naming an organ that is not in the scene.
name: corpus
organs:
  - name: liver
    shape: "sphere:r=0.05"
    precision: 0.01
events:
  - {type: add_particles, time: 0.1, organ: livr, where: [0, 0, 0], count: 3}
