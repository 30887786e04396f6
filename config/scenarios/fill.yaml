# Filling (the paper's Fig. 6 right): particles added inside a closed LJ skin push it out and the
# volume grows by about the volume they occupy in the packing (count x rest volume / particle
# count); at t = 0.35 s the same number is removed again and the organ shrinks back
# (test: FillGrowsVolume).
name: fill
duration: 0.6
gravity: [0, 0, 0]
integrator: {method: semi_implicit_euler, dt: 1.0e-4, max_substeps: 16}
output: {interval: 0.01}
organs:
  - name: bladder
    shape: "sphere:r=0.03"
    # The fcc lattice, not the default layered fill: the growth's closed form (count x rest volume
    # / particle count) is the uniform packing's; with the layered fill the skin grows by -0.18 of
    # it with 500 relaxation steps and by 0.75-0.80 with 5 000-20 000, where the lattice grows by
    # 1.01 (seed 1; bound 0.7-1.3).
    fill: lattice
    layers:
      - {name: skin, radius: 0.003, density: 1060, lj: {m: 12, n: 6, e: 1.5e-5}}
    relax_steps: 500
    links: {mode: lj, drag: 5.0e-3, lj: {cutoff: 1.8}}
events:
  - {type: add_particles, time: 0.02, organ: bladder, where: [0, 0, 0], region_radius: 0.015, count: 60}
  - {type: remove_particles, time: 0.35, organ: bladder, where: [0, 0, 0], region_radius: 0.03, count: 60}
