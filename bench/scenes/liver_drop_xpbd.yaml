# A liver-sized spring organ (config/patients/phantom/liver.stl, 92 x 138 x 146 mm, about 10k
# particles of R = 3 mm) dropped from 10 mm onto a table (a static box), 1 s, under the xpbd
# solver at dt = 1/60 s with the volume term (bulk_modulus). The same organ as
# liver_drop_explicit.yaml (the explicit reference at its own stable dt) and
# liver_drop_xpbd_nobulk.yaml (no volume term). docs/anim.md gives the figures and the command:
#   organ_tool simulate bench/scenes/liver_drop_xpbd.yaml --threads 1 --out /tmp/x.csv
name: liver_drop_xpbd
duration: 1.0
gravity: [0, 0, -9.81]
integrator: {method: xpbd, dt: 0.016666666666666666}
output: {interval: 0.1}
organs:
  - name: liver
    mesh: ../../config/patients/phantom/liver.stl
    units: mm
    pose: {position: [0, 0, 0.01]}
    fill: lattice
    layers:
      - {name: skin, radius: 0.003, density: 1060}
    bulk_modulus: 1.0e6
    links: {mode: springs, drag: 1.0e-2, springs: {ks: 100.0, kd: 0.0, range: 1.5}}
obstacles:
  - name: table
    type: box
    half_extents: [0.3, 0.3, 0.02]
    pose: {position: [-0.058, 0.01, -0.175]}
    friction: 0.3
