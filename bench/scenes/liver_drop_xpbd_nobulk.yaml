# liver_drop_xpbd.yaml without the volume term (bulk_modulus): the volume loss of the springs
# alone under the xpbd solver.
#   organ_tool simulate bench/scenes/liver_drop_xpbd_nobulk.yaml --threads 1 --out /tmp/n.csv
name: liver_drop_xpbd_nobulk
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
    links: {mode: springs, drag: 1.0e-2, springs: {ks: 100.0, kd: 0.0, range: 1.5}}
obstacles:
  - name: table
    type: box
    half_extents: [0.3, 0.3, 0.02]
    pose: {position: [-0.058, 0.01, -0.175]}
    friction: 0.3
