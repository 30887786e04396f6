# liver_drop_xpbd.yaml under the explicit reference (semi-implicit Euler at dt = 1e-4 s, below the
# springs' stability limit), without a volume term (as the explicit scenes run today).
#   organ_tool simulate bench/scenes/liver_drop_explicit.yaml --threads 1 --out /tmp/e.csv
name: liver_drop_explicit
duration: 1.0
gravity: [0, 0, -9.81]
integrator: {method: semi_implicit_euler, dt: 1.0e-4, max_substeps: 16}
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
