# The default patient: a breathing thorax phantom (docs/phantom.md), in the patient frame
# (DICOM patient coordinates, metres: +x the patient's left, +y posterior, +z superior).
# Rest state = end-exhale; z = 0 is the top of the right hemidiaphragm.
#
# Geometry: the design numbers of phantom/phantom.hpp (PhantomDesign). The boundary files under
# phantom/ were written by `organ_tool phantom --out config/patients/phantom`; the obstacle boxes
# below are copies of `organ_tool phantom --print` (test/unit/phantom/phantom_test.cpp checks that
# they match the generator). Input paths exercised: DICOM RTSTRUCT ROIs (`rtstruct` + `roi`: the
# lungs, the liver and the tumour zone, the path a user's planning data takes) and a mesh file
# (body OBJ in mm).
#
# Breathing: a Lujan cos^4 signal (period 4 s, a(0) = 0: phi = pi/2, peak inhale at t = 2 s)
# drives the hemidiaphragms and the abdomen 15 mm inferiorly and expands the five chest-wall boxes
# by 1.5 % about a point in front of the spine at the apex level. The lungs are soft, repulsive-only
# Lennard-Jones organs (m = 4, n = 2, cut at r0: a compressible foam) whose particles are inflated by
# 25 % (zone radii 1.25 x the reconstructed 11 mm): they press on the walls at rest, so when the
# diaphragm descends and the chest wall expands they FILL the space (the pleural coupling), the
# lower lobe following the diaphragm more than the upper lobe. The tumour zone is ten times stiffer.
# The liver (springs) is pushed down by the right hemidiaphragm and back up by the abdomen block;
# the body (springs, coarse) is pushed anteriorly by the chest wall.
name: phantom
duration: 16.0
gravity: [0, 0, 0]
integrator: {method: semi_implicit_euler, dt: 4.0e-3, max_substeps: 16}
respiration: {model: lujan, period: 4.0, amplitude: 1.0, n: 2, phi: 1.5707963267948966}
contact: {e: 2.0e-4, m: 12, n: 6}
output: {interval: 0.02}
organs:
  - name: right_lung
    # ROI right_lung of the structure set: the cavity above the right hemidiaphragm, right of
    # the midline, minus the heart (traced on 5 mm slices, closed by shape-based interpolation)
    rtstruct: phantom/thorax_rtstruct.dcm
    roi: right_lung
    fill: reconstruct
    seed: 1
    density: 600
    layers:
      - {name: nucleus, radius: 0.011, band_min: 0.033, band_max: 10.0, lj: {m: 4, n: 2, e: 3.0e-4}}
      - {name: skin, radius: 0.011, band_max: 0.033, lj: {m: 4, n: 2, e: 3.0e-4}}
    links: {mode: lj, drag: 2.0e-2, lj: {m: 4, n: 2, e: 3.0e-4, cutoff: 1.0001}}
    zones:
      - {name: inflated_nucleus, layer: nucleus, radius: 0.01375}
      - {name: inflated_skin, layer: skin, radius: 0.01375}
      - {name: tumour, rtstruct: phantom/thorax_rtstruct.dcm, roi: tumour_gtv, radius: 0.01375, lj: {e: 3.0e-3}}
    tracked_points:
      - {name: tumour, position: [-0.075, 0.035, 0.035]}
      - {name: upper_lobe, position: [-0.06, -0.01, 0.14]}
  - name: left_lung
    # ROI left_lung of the structure set
    rtstruct: phantom/thorax_rtstruct.dcm
    roi: left_lung
    fill: reconstruct
    seed: 2
    density: 600
    layers:
      - {name: nucleus, radius: 0.011, band_min: 0.033, band_max: 10.0, lj: {m: 4, n: 2, e: 3.0e-4}}
      - {name: skin, radius: 0.011, band_max: 0.033, lj: {m: 4, n: 2, e: 3.0e-4}}
    links: {mode: lj, drag: 2.0e-2, lj: {m: 4, n: 2, e: 3.0e-4, cutoff: 1.0001}}
    zones:
      - {name: inflated_nucleus, layer: nucleus, radius: 0.01375}
      - {name: inflated_skin, layer: skin, radius: 0.01375}
  - name: liver
    # ROI liver of the structure set (phantom/liver.stl is the same shape as a mesh, an example
    # input of `organ_tool inspect` / `reconstruct`)
    rtstruct: phantom/thorax_rtstruct.dcm
    roi: liver
    fill: reconstruct
    seed: 3
    density: 1060
    layers:
      - {name: nucleus, radius: 0.018, band_min: 0.03, band_max: 10.0}
      - {name: skin, radius: 0.01, band_max: 0.03}
    links: {mode: springs, drag: 5.0e-2, springs: {ks: 20.0, kd: 0.0, range: 1.5}}
    surface: {color: [0.55, 0.22, 0.18], alpha: 0.85}
    tracked_points:
      - {name: liver_centre, position: [-0.06, 0.01, -0.07]}
  - name: body
    mesh: phantom/body.obj
    units: mm
    fill: reconstruct
    seed: 4
    density: 1000
    layers:
      - {name: skin, radius: 0.016}
    links: {mode: springs, drag: 5.0e-2, springs: {ks: 20.0, kd: 0.0, range: 1.5}}
    # rviz: a faint skin without its particles, so that the organs inside can be seen
    surface: {color: [0.93, 0.80, 0.70], alpha: 0.12, particle_markers: false}
    tracked_points:
      - {name: anterior_surface, position: [0, -0.096, 0.05]}
# Obstacles (copied verbatim from `organ_tool phantom --print`): the chest wall's five 12 mm
# boxes expand 1.5 % about a point in front of the spine at the apex level; the hemidiaphragms
# (2 cm slabs, posterior side 10 degrees lower) and the abdomen block under the liver move 15 mm
# inferiorly on inhale; the heart is a static sphere; the couch is a plane under the back.
obstacles:
  - name: chest_wall_right
    type: box
    half_extents: [0.006, 0.087, 0.177]
    pose: {position: [-0.116, 0.01, 0.005]}
    motion: {type: respiration, travel: 0, expansion: 0.015, center: [0, 0.05, 0.17]}
  - name: chest_wall_left
    type: box
    half_extents: [0.006, 0.087, 0.177]
    pose: {position: [0.116, 0.01, 0.005]}
    motion: {type: respiration, travel: 0, expansion: 0.015, center: [0, 0.05, 0.17]}
  - name: chest_wall_anterior
    type: box
    half_extents: [0.122, 0.006, 0.177]
    pose: {position: [0, -0.071, 0.005]}
    motion: {type: respiration, travel: 0, expansion: 0.015, center: [0, 0.05, 0.17]}
  - name: chest_wall_posterior
    type: box
    half_extents: [0.122, 0.006, 0.177]
    pose: {position: [0, 0.091, 0.005]}
    motion: {type: respiration, travel: 0, expansion: 0.015, center: [0, 0.05, 0.17]}
  - name: chest_wall_top
    type: box
    half_extents: [0.122, 0.087, 0.006]
    pose: {position: [0, 0.01, 0.176]}
    motion: {type: respiration, travel: 0, expansion: 0.015, center: [0, 0.05, 0.17]}
  - name: diaphragm_right
    type: box
    half_extents: [0.063, 0.0804863, 0.01]
    pose: {position: [-0.053, 0.00826352, -0.00984808], rpy: [-0.174533, 0, 0]}
    motion: {type: respiration, direction: [0, 0, -1], travel: 0.015}
  - name: diaphragm_left
    type: box
    half_extents: [0.063, 0.0804863, 0.01]
    pose: {position: [0.053, 0.00826352, -0.0248481], rpy: [-0.174533, 0, 0]}
    motion: {type: respiration, direction: [0, 0, -1], travel: 0.015}
  - name: abdomen
    type: box
    half_extents: [0.046, 0.069, 0.005]
    pose: {position: [-0.058, 0.01, -0.16]}
    motion: {type: respiration, direction: [0, 0, -1], travel: 0.015}
  - name: heart
    type: sphere
    radius: 0.055
    pose: {position: [0.03, -0.02, 0.02]}
  - name: couch
    type: plane
    normal: [0, -1, 0]
    size: 0.3
    pose: {position: [0, 0.135, 0.02]}
# Planning targets (docs/planning.md): the tumour zone's deformed surface, and its centre point.
targets:
  - {name: GTV, organ: right_lung, zone: tumour}
  - {name: GTV_centre, organ: right_lung, tracked_points: [tumour]}
