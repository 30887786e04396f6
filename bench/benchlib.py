"""Helpers of ./scripts/bench (docs/bench.md): mesh files, tetgen, the generated scenes.

Standard library only (Debian's python3), so that the benchmark needs nothing outside the repo
and Debian packages.
"""
import math
import os
import struct
import subprocess

# The material of config/scenarios/breathing.yaml (skin radius 4 mm), scaled to another radius R
# as `organ_tool simulate --scale` does (scaleSceneResolution: e and drag ~ R^3, ks ~ R, dt ~ R).
BREATHING_RADIUS = 0.004  # [m]
BREATHING_E = 4.0e-5  # [J]
BREATHING_DRAG = 2.0e-2  # [N s/m]
BREATHING_DT = 2.0e-4  # [s]
DENSITY = 1060.0  # [kg/m^3]

METHODS = {"explicit": "semi_implicit_euler", "xpbd": "xpbd"}


def read_stl(path):
    """Vertices (merged when bit-identical) and triangles of a binary or ASCII STL."""
    data = open(path, "rb").read()
    index, verts, tris = {}, [], []

    def vid(v):
        if v not in index:
            index[v] = len(verts)
            verts.append(v)
        return index[v]

    n = struct.unpack_from("<I", data, 80)[0] if len(data) >= 84 else -1
    if n >= 0 and len(data) == 84 + 50 * n:
        for i in range(n):
            o = 84 + 50 * i
            tris.append(tuple(vid(struct.unpack_from("<3f", data, o + 12 + 12 * k)) for k in range(3)))
    else:
        tri = []
        for line in data.decode("ascii", "replace").splitlines():
            w = line.split()
            if w and w[0] == "vertex":
                tri.append(vid(tuple(float(x) for x in w[1:4])))
                if len(tri) == 3:
                    tris.append(tuple(tri))
                    tri = []
    return verts, tris


def read_obj(path):
    verts, tris = [], []
    for line in open(path):
        w = line.split()
        if not w:
            continue
        if w[0] == "v":
            verts.append(tuple(float(x) for x in w[1:4]))
        elif w[0] == "f":
            ids = [int(x.split("/")[0]) - 1 for x in w[1:]]
            for k in range(1, len(ids) - 1):
                tris.append((ids[0], ids[k], ids[k + 1]))
    return verts, tris


def is_closed(tris):
    """Every edge shared by exactly two triangles, in opposite directions."""
    edges = {}
    for t in tris:
        for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            edges[(a, b)] = edges.get((a, b), 0) + 1
    return all(c == 1 and edges.get((b, a), 0) == 1 for (a, b), c in edges.items())


def volume(verts, tris):
    v = 0.0
    for a, b, c in tris:
        (ax, ay, az), (bx, by, bz), (cx, cy, cz) = verts[a], verts[b], verts[c]
        v += ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
    return abs(v) / 6.0


def bounds(verts):
    return [min(v[k] for v in verts) for k in range(3)], [max(v[k] for v in verts) for k in range(3)]


def write_off(path, verts, tris):
    with open(path, "w") as f:
        f.write("OFF\n%d %d 0\n" % (len(verts), len(tris)))
        for v in verts:
            f.write("%.9g %.9g %.9g\n" % v)
        for t in tris:
            f.write("3 %d %d %d\n" % t)


def tetgen(off_path, volume_bound, quiet=True):
    """Runs `tetgen -pq1.414Ya<bound>` on an OFF file; returns (nodes, seconds, output base)."""
    import time

    args = ["tetgen", "-pq1.414Ya%.6g" % volume_bound] + (["-Q"] if quiet else []) + [off_path]
    t0 = time.monotonic()
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
    seconds = time.monotonic() - t0
    base = off_path[: -len(".off")] + ".1"
    with open(base + ".node") as f:
        nodes = int(f.readline().split()[0])
    return nodes, seconds, base


def tetgen_for_nodes(off_path, target, tolerance=0.1, tries=8):
    """Volume bound [mesh units^3] for which tetgen -pq1.414Y makes target nodes (+-tolerance).

    Model N(a) = N_min + c / a (N_min: the surface's nodes and the quality refinement, from an
    unbounded run), refined by secant steps on that model. Returns (bound, nodes, seconds, base)
    of the last run, or raises ValueError when target is below N_min."""
    verts, tris = read_off(off_path)
    v = volume(verts, tris)
    n_min, _, _ = tetgen(off_path, v)
    if target < n_min * (1 - tolerance):
        raise ValueError("%s: tetgen makes at least %d nodes, more than %d" % (off_path, n_min, target))
    c = v / 2.0  # first guess: the mean element is half the bound, six elements per node
    a = c / max(target - n_min, 1.0)
    for _ in range(tries):
        n, s, base = tetgen(off_path, a)
        if abs(n - target) <= tolerance * target:
            return a, n, s, base
        c = max((n - n_min), 1.0) * a
        a = c / max(target - n_min, 1.0)
    return a, n, s, base


def read_off(path):
    with open(path) as f:
        words = f.read().split()
    assert words[0] == "OFF"
    nv, nf = int(words[1]), int(words[2])
    p = 4
    verts = []
    for _ in range(nv):
        verts.append(tuple(float(x) for x in words[p : p + 3]))
        p += 3
    tris = []
    for _ in range(nf):
        k = int(words[p])
        ids = [int(x) for x in words[p + 1 : p + 1 + k]]
        p += 1 + k
        for j in range(1, k - 1):
            tris.append((ids[0], ids[j], ids[j + 1]))
    return verts, tris


def material(radius):
    """Breathing material at skin radius R: (e [J], drag [N s/m], explicit dt [s])."""
    f = (radius / BREATHING_RADIUS) ** 3
    return BREATHING_E * f, BREATHING_DRAG * f, BREATHING_DT * radius / BREATHING_RADIUS


def integrator_yaml(method, dt, threads):
    if method not in METHODS:
        raise ValueError("method must be one of %s" % ", ".join(METHODS))
    return "integrator: {method: %s, dt: %.6g, max_substeps: 16, threads: %d}" % (
        METHODS[method], dt, threads)


def volume_yaml(method):
    """The xpbd scenes carry the organ's volume term (bulk modulus 1 MPa, as
    bench/scenes/liver_drop_xpbd.yaml); the explicit ones keep the reference without it."""
    return "    bulk_modulus: 1.0e6\n" if method == "xpbd" else ""


def drop_scene(mesh, units, radius, method="explicit", dt=None, duration=1.0, gap=0.005,
               threads=1, interval=0.05, friction=0.2):
    """A spring organ (lattice fill, one layer of radius R, the breathing material) whose lowest
    point is `gap` above a static 1 m thick box (the table), under gravity. Returns YAML text."""
    verts, _ = read_stl(mesh)
    scale = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}[units]
    lo, hi = bounds(verts)
    lo = [x * scale for x in lo]
    hi = [x * scale for x in hi]
    e, drag, dt_explicit = material(radius)
    if dt is None:
        dt = dt_explicit if method == "explicit" else 1.0 / 60.0
    cx, cy = 0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])
    return f"""# Generated by bench/make_scene.py drop: {os.path.basename(mesh)} dropped {gap * 1e3:g} mm onto a table.
name: bench_drop
duration: {duration:.6g}
gravity: [0, 0, -9.81]
{integrator_yaml(method, dt, threads)}
output: {{interval: {interval:.6g}}}
organs:
  - name: organ
    mesh: {os.path.abspath(mesh)}
    units: {units}
    fill: lattice
    layers:
      - {{name: skin, radius: {radius:.6g}, density: {DENSITY:g}, lj: {{m: 12, n: 6, e: {e:.6g}}}}}
    links: {{mode: springs, drag: {drag:.6g}, springs: {{kd: 0.0, range: 1.5}}}}
{volume_yaml(method)}obstacles:
  - name: table
    type: box
    half_extents: [1, 1, 0.5]
    friction: {friction:g}
    pose: {{position: [{cx:.6g}, {cy:.6g}, {lo[2] - gap - 0.5:.6g}]}}
"""


# The organ of config/scenarios/breathing.yaml: an ellipsoid of semi-axes 6 x 4 x 3 cm.
ELLIPSOID = (0.06, 0.04, 0.03)


def breathing_radius(particles):
    """Skin radius whose fcc lattice (4 sqrt(2) R^3 per particle) fills the ellipsoid with about
    `particles` particles."""
    a, b, c = ELLIPSOID
    return (4.0 / 3.0 * math.pi * a * b * c / (4.0 * math.sqrt(2.0) * particles)) ** (1.0 / 3.0)


def breathing_scene(radius, method="explicit", dt=None, duration=1.0, threads=1, interval=0.05):
    """config/scenarios/breathing.yaml at skin radius R (the same material, scaled): a spring
    organ between a Lujan-driven diaphragm (15 mm travel, 4 s) and a fixed wall."""
    a, b, c = ELLIPSOID
    e, drag, dt_explicit = material(radius)
    if dt is None:
        dt = dt_explicit if method == "explicit" else 1.0 / 60.0
    return f"""# Generated by bench/make_scene.py breathing: config/scenarios/breathing.yaml at R = {radius:.6g} m.
name: bench_breathing
duration: {duration:.6g}
gravity: [0, 0, -9.81]
{integrator_yaml(method, dt, threads)}
respiration: {{model: lujan, period: 4.0, amplitude: 1.0, n: 2, phi: 0.0}}
output: {{interval: {interval:.6g}}}
organs:
  - name: liver
    shape: "ellipsoid:a={a:g},b={b:g},c={c:g},center=0;0;0.0155"
    fill: lattice
    layers:
      - {{name: skin, radius: {radius:.6g}, density: {DENSITY:g}, lj: {{m: 12, n: 6, e: {e:.6g}}}}}
    links: {{mode: springs, drag: {drag:.6g}, springs: {{kd: 0.0, range: 1.5}}}}
{volume_yaml(method)}obstacles:
  - name: diaphragm
    type: plane
    normal: [0, 0, 1]
    friction: 0.3
    motion: {{type: respiration, direction: [0, 0, -1], travel: 0.015}}
  - name: wall
    type: plane
    normal: [0, 0, -1]
    pose: {{position: [0, 0, 0.0465]}}
    friction: 0.3
"""
