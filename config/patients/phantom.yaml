# The default patient: a breathing thorax phantom (docs/phantom.md), in the patient frame
# (DICOM patient coordinates, metres: +x the patient's left, +y posterior, +z superior).
# Rest state = end-exhale; z = 0 is the top of the right hemidiaphragm.
#
# Geometry: the design numbers of phantom/phantom.hpp (PhantomDesign), smooth implicit shapes: a
# rounded rib cage (rounded apices and costal corners), two hemidiaphragm domes (spherical shells,
# the right crest 15 mm higher), the heart, the mediastinum and the spine between and behind the
# lungs, the liver under the right dome with its domed top, the stomach under the left dome, the
# abdominal contents under the liver, the body (chest and abdomen). The boundary files under
# phantom/ were written by `organ_tool phantom --out config/patients/phantom`; the obstacles below
# are copies of `organ_tool phantom --print` (test/unit/phantom/phantom_test.cpp checks that they
# match the generator). Input paths exercised: DICOM RTSTRUCT ROIs (`rtstruct` + `roi`: the lungs,
# the liver and the tumour zone, the path a user's planning data takes) and a mesh file (body OBJ
# in mm).
#
# Breathing: a Lujan cos^4 signal (period 4 s, a(0) = 0: phi = pi/2, peak inhale at t = 2 s)
# drives the hemidiaphragms down and flattens them (their crests 15 mm, their recesses
# 12.9-14.2 mm: a translation and an SI scale about a base plane below each crest), the stomach
# and the abdomen block 15 mm inferiorly, expands the abdominal contents (the abdominal wall
# moves out) and, 0.5 s later, the chest wall by 3.5 % LR and 3 % AP, not SI, about a point in
# front of the spine (pump handle: the anterior wall moves most; bucket handle: the lateral walls
# move out). The lungs are elastic spring organs at rest
# in their contours (they recoil) held by the pleura (`attach`: a frictionless normal spring to
# the chest wall, their dome, the heart, the mediastinum and the spine): they follow the walls
# and slide along them, so the lower lobe follows the diaphragm more than the upper lobe. The
# tumour zone is ten times stiffer. The liver (springs, with a volume term) is pushed down by the
# right dome and back up by the abdomen block; the body (springs, coarse) is held on the rib cage
# by its own attachment and pushed out by the abdominal contents.
name: phantom
duration: 16.0
gravity: [0, 0, 0]
integrator: {method: semi_implicit_euler, dt: 4.0e-3, max_substeps: 16}
respiration: {model: lujan, period: 4.0, amplitude: 1.0, n: 2, phi: 1.5707963267948966}
# project_rest: the few model particles that cross a wall at rest (the contours and the walls
# overlap by up to 5 mm) are moved out before the springs take their rest lengths.
contact: {e: 2.0e-4, m: 12, n: 6, project_rest: true}
output: {interval: 0.02}
organs:
  - name: right_lung
    # ROI right_lung of the structure set: the cavity above the right hemidiaphragm, right of
    # the midline, minus the heart (traced on 5 mm slices, closed by shape-based interpolation)
    rtstruct: phantom/thorax_rtstruct.dcm
    roi: right_lung
    fill: reconstruct
    # no edge particles (docs/recon.md): at this 11 mm skin the contours' rims and the body's
    # thin shell would take 541 of them, of about 1/55 to 1/2 of a skin particle's mass, which
    # the explicit 4 ms step carries only by sub-stepping (real-time factor 0.36 against 3.7)
    edge_radius_ratio: 1.0
    seed: 1
    density: 600
    layers:
      - {name: nucleus, radius: 0.011, band_min: 0.033, band_max: 10.0, lj: {m: 4, n: 2, e: 3.0e-4}}
      - {name: skin, radius: 0.011, band_max: 0.033, lj: {m: 4, n: 2, e: 3.0e-4}}
    links: {mode: springs, drag: 2.0e-2, springs: {ks: 10.0, kd: 0.0, range: 1.5}}
    # the pleura: held against the rib cage, the dome, the heart, the mediastinum and the spine,
    # sliding along them
    attach: {obstacles: [chest_wall, diaphragm_right, heart, mediastinum, spine], stiffness: 200.0, band: 0.008}
    surface: {resolution: 0.004, alpha: 0.38}
    zones:
      - {name: tumour, rtstruct: phantom/thorax_rtstruct.dcm, roi: tumour_gtv, ks: 100.0}
    tracked_points:
      - {name: tumour, position: [-0.075, 0.035, 0.035]}
      - {name: upper_lobe, position: [-0.06, -0.01, 0.14]}
      # SI profile from apex to base (the validation table's row)
      - {name: si_1, position: [-0.06, 0.02, 0.14]}
      - {name: si_2, position: [-0.06, 0.02, 0.11]}
      - {name: si_3, position: [-0.06, 0.02, 0.08]}
      - {name: si_4, position: [-0.06, 0.02, 0.05]}
      - {name: si_5, position: [-0.06, 0.02, 0.02]}
  - name: left_lung
    # ROI left_lung of the structure set
    rtstruct: phantom/thorax_rtstruct.dcm
    roi: left_lung
    fill: reconstruct
    edge_radius_ratio: 1.0
    seed: 2
    density: 600
    layers:
      - {name: nucleus, radius: 0.011, band_min: 0.033, band_max: 10.0, lj: {m: 4, n: 2, e: 3.0e-4}}
      - {name: skin, radius: 0.011, band_max: 0.033, lj: {m: 4, n: 2, e: 3.0e-4}}
    links: {mode: springs, drag: 2.0e-2, springs: {ks: 10.0, kd: 0.0, range: 1.5}}
    attach: {obstacles: [chest_wall, diaphragm_left, heart, mediastinum, spine], stiffness: 200.0, band: 0.008}
    surface: {resolution: 0.004, alpha: 0.38}
  - name: liver
    # ROI liver of the structure set (phantom/liver.stl is the same shape as a mesh, an example
    # input of `organ_tool inspect` / `reconstruct`)
    rtstruct: phantom/thorax_rtstruct.dcm
    roi: liver
    fill: reconstruct
    edge_radius_ratio: 1.0
    seed: 3
    density: 1060
    layers:
      - {name: nucleus, radius: 0.018, band_min: 0.03, band_max: 10.0}
      - {name: skin, radius: 0.01, band_max: 0.03}
    # nearly incompressible: a volume term (30 kPa) on its surface
    bulk_modulus: 3.0e4
    links: {mode: springs, drag: 5.0e-2, springs: {ks: 20.0, kd: 0.0, range: 1.5}}
    surface: {color: [0.55, 0.22, 0.18], alpha: 0.85, resolution: 0.006}
    tracked_points:
      - {name: liver_centre, position: [-0.06, 0.01, -0.07]}
      - {name: liver_dome, position: [-0.055, 0, -0.035]}
  - name: body
    mesh: phantom/body.obj
    units: mm
    fill: reconstruct
    edge_radius_ratio: 1.0
    seed: 4
    density: 1000
    layers:
      - {name: skin, radius: 0.016}
    links: {mode: springs, drag: 5.0e-2, springs: {ks: 20.0, kd: 0.0, range: 1.5}}
    # rviz: a faint skin without its particles, so that the organs inside can be seen
    surface: {color: [0.93, 0.80, 0.70], alpha: 0.12, particle_markers: false}
    # its inner side held on the rib cage (sliding): the anterior chest moves with the ribs
    attach: {obstacles: [chest_wall], stiffness: 200.0, band: 0.008}
    tracked_points:
      - {name: anterior_surface, position: [0, -0.096, 0.05]}
      - {name: abdomen_surface, position: [0, -0.1, -0.28]}
# Obstacles (copied verbatim from `organ_tool phantom --print`): the chest wall, a smooth 12 mm
# shell round the rib cage (open at the bottom), expands 3.5 % LR and 3 % AP (not SI) about a
# point in front of the spine, 0.5 s behind the diaphragm (pump and bucket handle, with a phase
# lag); the hemidiaphragms (upper halves of 2 cm spherical shells, the right crest 15 mm higher,
# clipped at the chest wall's middle surface) descend and flatten (expansion [0, 0, -0.05] about a
# plane 45 mm below each crest, on top of a 13.4 mm translation: the crests move 15 mm); the
# abdomen block under the liver and the stomach move 15 mm inferiorly on inhale; the abdominal
# contents expand anteriorly and laterally with them; the heart, the mediastinum and the spine
# are static; the couch is a plane under the back.
obstacles:
  - name: chest_wall
    type: shape
    shape: "difference(box:x=0.244,y=0.174,z=0.354,round=0.057,center=0;0.01;0.005 | box:x=0.22,y=0.15,z=0.63,round=0.045,center=0;0.01;-0.145):center=0;-0.01;-0.005"
    pose: {position: [0, 0.01, 0.005]}
    motion: {type: respiration, travel: 0, expansion: [0.035, 0.03, 0], center: [0, 0.05, 0.17], lag: 0.5}
  - name: diaphragm_right
    type: shape
    shape: "intersection(difference(sphere:r=0.105,center=-0.055;0;-0.105 | sphere:r=0.085,center=-0.055;0;-0.105) | box:x=1,y=1,z=1,center=0;0;0.395 | box:x=0.232,y=0.162,z=0.342,round=0.051,center=0;0.01;0.005):center=0.033;-0.01;0.052"
    pose: {position: [-0.033, 0.01, -0.052]}
    motion: {type: respiration, direction: [0, 0, -1], travel: 0.0134211, expansion: [0, 0, -0.05], center: [-0.055, 0, -0.045]}
  - name: diaphragm_left
    type: shape
    shape: "intersection(difference(sphere:r=0.105,center=0.055;0;-0.12 | sphere:r=0.085,center=0.055;0;-0.12) | box:x=1,y=1,z=1,center=0;0;0.38 | box:x=0.232,y=0.162,z=0.342,round=0.051,center=0;0.01;0.005):center=-0.033;-0.01;0.068"
    pose: {position: [0.033, 0.01, -0.068]}
    motion: {type: respiration, direction: [0, 0, -1], travel: 0.0134211, expansion: [0, 0, -0.05], center: [0.055, 0, -0.06]}
  - name: abdomen
    type: box
    half_extents: [0.052, 0.069, 0.005]
    pose: {position: [-0.052, 0.01, -0.195]}
    motion: {type: respiration, direction: [0, 0, -1], travel: 0.015}
  - name: stomach
    type: shape
    shape: "ellipsoid:a=0.045,b=0.06,c=0.045"
    pose: {position: [0.06, 0, -0.1]}
    motion: {type: respiration, direction: [0, 0, -1], travel: 0.015}
  - name: abdominal_contents
    type: shape
    shape: "ellipsoid:a=0.115,b=0.085,c=0.055"
    pose: {position: [0, 0.01, -0.285]}
    motion: {type: respiration, travel: 0, expansion: 0.14, center: [0, 0.095, -0.285]}
  - name: heart
    type: sphere
    radius: 0.055
    pose: {position: [0.03, -0.02, 0.02]}
  - name: mediastinum
    type: capsule
    radius: 0.02
    length: 0.08
    pose: {position: [0, 0.005, 0.09]}
  - name: spine
    type: capsule
    radius: 0.017
    length: 0.26
    pose: {position: [0, 0.08, -0.05]}
  - name: couch
    type: plane
    normal: [0, -1, 0]
    size: 0.3
    pose: {position: [0, 0.135, -0.05]}
# Planning targets (docs/planning.md): the tumour zone's deformed surface, and its centre point.
targets:
  - {name: GTV, organ: right_lung, zone: tumour}
  - {name: GTV_centre, organ: right_lung, tracked_points: [tumour]}
