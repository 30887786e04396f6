# gating_real.test: a target carried rigidly by a Lujan driver through the real node. A slab one
# particle thick (particles of radius 4 mm in the plane z = 0, no gravity) lies between two
# parallel planes 8 mm apart that the respiration driver moves together by
# travel * cos^(2n)(pi t / tau - phi) along +z (tau = 2 s, travel 15 mm, n = 2, phi = pi / 2, so that
# the planes start at end-exhale, where the slab was filled: a phase at which the planes had
# already moved would start the slab inside the floor, which the node refuses): every
# particle touches both planes, so the contact projection puts it exactly on the mid-plane, and
# the tumour zone (a sphere of 3 mm in the slab) moves rigidly with the planes, 0 at end-exhale.
name: gating_real
duration: 1000.0
gravity: [0, 0, 0]
integrator: {method: semi_implicit_euler, dt: 1.0e-3}
respiration: {model: lujan, period: 2.0, amplitude: 1.0, n: 2, phi: 1.5707963267948966}
organs:
  - name: slab
    shape: "box:x=0.03,y=0.03,z=0.0095"
    fill: lattice  # the closed form needs the one lattice level of particles in the plane
    seed: 2  # the lattice's random offset: one level of 6 particles at z = -0.18 mm fits the box
    layers:
      - {name: skin, radius: 0.004, density: 1060}
    links: {mode: springs, springs: {ks: 5.0}}
    surface: {resolution: 0.001}
    zones:
      - {name: tumour, shape: "sphere:r=0.003"}
targets:
  - {name: gtv, organ: slab, zone: tumour}
obstacles:
  - name: floor
    type: plane
    normal: [0, 0, 1]
    pose: {position: [0, 0, -0.004]}
    motion: {type: respiration, direction: [0, 0, 1], travel: 0.015}
  - name: lid
    type: plane
    normal: [0, 0, -1]
    pose: {position: [0, 0, 0.004]}
    motion: {type: respiration, direction: [0, 0, 1], travel: 0.015}
