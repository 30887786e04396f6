#!/usr/bin/python3
"""ROS client of scripts/demo: watches the organ_model node reconstruct and breathe the phantom,
and prints the summary. Every number it prints comes from the node's topics and services:
~reconstruction_reports / ~get_model_info (particles, reconstruction quality), ~state (organ
volumes, tracked points, simulated time), the patient config (the diaphragm driver: its travel
and SI flattening, applied to the crest at the ~state respiration amplitude).

    demo_client.py [--node /organ_model] [--cycles N] [--settle S] [--timeout S]
                   [--csv motion.csv] [--json summary.json]

The summary follows phantom/phantom.hpp's BreathingMonitor (the C++ path of organ_tool phantom
--simulate and of test/unit/phantom/phantom_test.cpp): peak-to-peak amplitudes after `settle` seconds,
lung volume change per breath as the mean per-cycle peak-to-peak of the summed lung volumes,
largest |volume / rest volume - 1| of the other organs over the whole run.
"""
import argparse
import bisect
import json
import math
import sys
import time

import rospy
from particle_organ_model.msg import OrganStateArray, ReconstructionReport
from particle_organ_model.srv import GetModelInfo, Reset
from rosgraph_msgs.msg import Log
from visualization_msgs.msg import Marker, MarkerArray

LUNGS = ("right_lung", "left_lung")
TUMOUR = ("right_lung", "tumour")
UPPER = ("right_lung", "upper_lobe")
BODY = ("body", "anterior_surface")
DIAPHRAGM = "diaphragm_right"
DIAPHRAGM_REST_TOP_Z = 0.0  # PhantomDesign::right_diaphragm_top_z


def log(msg):
    print(msg, flush=True)


class Recorder:
    def __init__(self, node):
        self.node = node
        self.samples = []
        self.diaphragm_z = None  # latest pose z of the diaphragm obstacle (from ~markers)
        self.diaphragm_ref = None
        self.recording = False
        self.t_wall0 = None
        self.t_sim0 = None
        self.last_sim = None
        self.last_wall = None
        self.reports = {}
        # The diaphragm driver (replaced by the patient config's): z of the crest at amplitude a
        # is c_z + (1 + e_z a) (z0 - travel a - c_z) (a translation, then an SI scale about
        # c_z: the dome flattens).
        self.travel = 0.015
        self.expansion_z = 0.0
        self.center_z = DIAPHRAGM_REST_TOP_Z

    def read_travel(self):
        try:
            import yaml
            path = rospy.get_param(self.node + "/patient_config")
            with open(path) as f:
                cfg = yaml.safe_load(f)
            for o in cfg.get("obstacles", []):
                if o.get("name") == DIAPHRAGM:
                    m = o["motion"]
                    self.travel = float(m["travel"])
                    e = m.get("expansion", 0.0)
                    self.expansion_z = float(e[2] if isinstance(e, list) else e)
                    if "center" in m:
                        self.center_z = float(m["center"][2])
                    elif self.expansion_z != 0.0:
                        self.center_z = float(o["pose"]["position"][2])
        except Exception as e:  # noqa: BLE001 - keep the default, say so
            log("demo: could not read the diaphragm travel from the config (%s); using %.3f m" %
                (e, self.travel))

    def on_markers(self, msg):
        for m in msg.markers:
            if m.ns == "obstacles" and m.type == Marker.TEXT_VIEW_FACING and m.text == DIAPHRAGM:
                self.diaphragm_z = m.pose.position.z

    def on_report(self, r):
        if r.organ not in self.reports:
            log("  reconstructed %-10s %5d particles  coverage max %5.1f mm p95 %5.1f mm  "
                "outside %d  %.1f s" % (r.organ, r.particles, 1e3 * r.coverage_max,
                                        1e3 * r.coverage_p95, r.outside, r.seconds))
        self.reports[r.organ] = r

    def on_rosout(self, m):
        if m.name == self.node and m.level >= Log.INFO and (
                "reconstruct" in m.msg.lower() or "fill" in m.msg.lower()):
            log("  [node] " + m.msg)

    def on_state(self, msg):
        if not self.recording or msg.paused:
            return
        organs = {o.name: o for o in msg.organs}
        try:
            pts = {(o.name, p.name): p.position for o in msg.organs for p in o.tracked_points}
            s = {
                "time": msg.sim_time,
                "amplitude": msg.respiration_amplitude,
                "tumour": pts[TUMOUR], "upper": pts[UPPER], "body": pts[BODY],
                "lung_volume": sum(organs[l].volume for l in LUNGS),
                "ratio": {o.name: o.volume_ratio for o in msg.organs},
                "particles": {o.name: o.particles for o in msg.organs},
                "points": {"%s/%s" % k: v for k, v in pts.items()},
                "lung_rest_volume": sum(organs[l].rest_volume for l in LUNGS),
            }
        except KeyError as e:
            rospy.logerr_throttle(5.0, "demo_client: missing organ or tracked point %s" % (e,))
            return
        if self.samples and not s["time"] > self.samples[-1]["time"]:
            return
        # The crest's position from its respiration driver (the obstacle label on ~markers is
        # published less often than ~state and lags).
        a = msg.respiration_amplitude
        s["diaphragm_z"] = self.center_z + (1.0 + self.expansion_z * a) * (
            DIAPHRAGM_REST_TOP_Z - self.travel * a - self.center_z)
        now = time.monotonic()
        if self.t_wall0 is None:
            self.t_wall0, self.t_sim0 = now, s["time"]
        self.last_wall, self.last_sim = now, s["time"]
        self.samples.append(s)


def peak_to_peak(values):
    return max(values) - min(values)


def summarise(samples, period, settle):
    w = [s for s in samples if s["time"] >= settle]
    if not w:
        raise RuntimeError("no sample after the settling time %.1f s" % settle)
    out = {}
    for key, name in (("tumour", "tumour_amplitude_mm"), ("upper", "upper_amplitude_mm")):
        out[name] = [1e3 * peak_to_peak([getattr(s[key], a) for s in w]) for a in "xyz"]
    out["diaphragm_amplitude_mm"] = 1e3 * peak_to_peak([s["diaphragm_z"] for s in w])
    out["tumour_to_diaphragm"] = (out["tumour_amplitude_mm"][2] / out["diaphragm_amplitude_mm"]
                                  if out["diaphragm_amplitude_mm"] > 0 else 0.0)
    t0 = w[0]["time"]
    cycles = int(math.floor((w[-1]["time"] - t0) / period + 1e-9))
    changes, rises = [], []
    for c in range(cycles):
        cyc = [s for s in w if t0 + c * period - 1e-9 <= s["time"] <= t0 + (c + 1) * period + 1e-9]
        changes.append(peak_to_peak([s["lung_volume"] for s in cyc]))
        rises.append(peak_to_peak([s["body"].y for s in cyc]))
    if not changes:
        changes = [peak_to_peak([s["lung_volume"] for s in w])]
        rises = [peak_to_peak([s["body"].y for s in w])]
    out["body_anterior_rise_mm"] = 1e3 * sum(rises) / len(rises)
    out["cycles"] = cycles
    out["analysed_seconds"] = w[-1]["time"] - t0
    out["lung_volume_change_l"] = 1e3 * sum(changes) / len(changes)
    out["lung_volume_change_max_l"] = 1e3 * max(changes)
    out["lung_rest_volume_l"] = 1e3 * samples[0]["lung_volume"]
    drift, organ = 0.0, ""
    for s in samples:
        for name, ratio in s["ratio"].items():
            if name in LUNGS:
                continue
            if abs(ratio - 1.0) > drift or not organ:
                drift, organ = abs(ratio - 1.0), name
    out["max_drift"], out["max_drift_organ"] = drift, organ
    return out


SEPPENWOOLDE = "Seppenwoolde et al. 2002"


def validation_rows(samples, period, settle):
    """The validation table of docs/phantom.md, with the definitions of core::phantomValidation
    (the lungs' boundary volume: their rest-surface volume from ~state). Returns a list of
    (name, value, lo, hi, unit, met, detail)."""
    w = [s for s in samples if s["time"] >= settle]
    t0 = w[0]["time"]
    cycles = int(math.floor((w[-1]["time"] - t0) / period + 1e-9))
    if cycles < 1:
        raise RuntimeError("no complete breathing cycle after %.1f s" % settle)
    rows = []

    def row(name, v, lo, hi, unit, detail=""):
        rows.append((name, v, lo, hi, unit, lo <= v <= hi, detail))

    def p2p(name, axis):
        return peak_to_peak([getattr(s["points"][name], axis) for s in w])

    def per_cycle(name, axis):
        total = 0.0
        for c in range(cycles):
            cyc = [s for s in w if t0 + c * period - 1e-9 <= s["time"] <= t0 + (c + 1) * period + 1e-9]
            total += peak_to_peak([getattr(s["points"][name], axis) for s in cyc])
        return total / cycles

    tum = "right_lung/tumour"
    row("tumour SI (lower lobe)", 1e3 * p2p(tum, "z"), 8.0, 16.0, "mm")
    row("tumour LR", 1e3 * p2p(tum, "x"), 0.0, 4.0, "mm")
    row("tumour AP", 1e3 * p2p(tum, "y"), 0.0, 4.0, "mm")
    amps = [1e3 * p2p("right_lung/si_%d" % k, "z") for k in range(1, 6)]
    rising = all(b > a for a, b in zip(amps, amps[1:]))
    rows.append(("SI amplitude rising apex -> base (5 points)", 1.0 if rising else 0.0, 1.0, 1.0,
                 "(1 = rising)", rising, ", ".join("%.1f" % a for a in amps) + " mm"))
    row("upper-lobe point SI", 1e3 * p2p("right_lung/upper_lobe", "z"), 0.0, 5.0, "mm")
    c0 = t0 + (cycles - 1) * period
    cyc = [s for s in w if c0 - 1e-9 <= s["time"] <= c0 + period + 1e-9]
    zs = [s["points"][tum].z for s in cyc]
    peak = zs.index(min(zs))
    zlo, zhi = min(zs), max(zs)

    def at(a, b, z):
        for k in range(a, b - 1):
            z0, z1 = zs[k], zs[k + 1]
            if (z0 - z) * (z1 - z) <= 0.0 and z0 != z1:
                f = (z - z0) / (z1 - z0)
                p0, p1 = cyc[k]["points"][tum], cyc[k + 1]["points"][tum]
                return (p0.x + f * (p1.x - p0.x), p0.y + f * (p1.y - p0.y))
        return None

    hyst = 0.0
    for q in range(13):
        z = zlo + (0.2 + 0.6 * q / 12.0) * (zhi - zlo)
        pi, pe = at(0, peak + 1, z), at(peak, len(cyc), z)
        if pi and pe:
            hyst = max(hyst, math.hypot(pi[0] - pe[0], pi[1] - pe[1]))
    row("hysteresis (tumour inhale/exhale paths)", 1e3 * hyst, 1.0, 3.0, "mm")
    changes = []
    for c in range(cycles):
        cc = [s for s in w if t0 + c * period - 1e-9 <= s["time"] <= t0 + (c + 1) * period + 1e-9]
        changes.append(peak_to_peak([s["lung_volume"] for s in cc]))
    row("tidal volume", 1e3 * sum(changes) / len(changes), 0.4, 0.7, "L")
    ex = [s["lung_volume"] for s in w if s["amplitude"] < 0.01]
    ref = w[0]["lung_rest_volume"]
    rel = 100.0 * (sum(ex) / len(ex) / ref - 1.0) if ex and ref > 0 else float("inf")
    row("lung volume at end-exhale vs its boundary", rel, -2.0, 2.0, "%")
    row("anterior chest AP", 1e3 * per_cycle("body/anterior_surface", "y"), 2.0, 6.0, "mm")
    row("abdomen AP", 1e3 * per_cycle("body/abdomen_surface", "y"), 5.0, 15.0, "mm")
    row("liver dome SI", 1e3 * p2p("liver/liver_dome", "z"), 10.0, 20.0, "mm")
    row("liver volume change", 100.0 * max(abs(s["ratio"]["liver"] - 1.0) for s in w), 0.0, 1.0,
        "%")
    times = [s["time"] for s in samples]

    def tumour_at(t):
        """The tumour at time t, linearly interpolated between the samples (None outside)."""
        if not samples or t < times[0] - 1e-9 or t > times[-1] + 1e-9:
            return None
        k = min(bisect.bisect_left(times, t), len(samples) - 1)
        q = samples[k]["points"][tum]
        if k == 0 or times[k] <= t:
            return (q.x, q.y, q.z)
        p = samples[k - 1]["points"][tum]
        f = (t - times[k - 1]) / (times[k] - times[k - 1])
        return (p.x + f * (q.x - p.x), p.y + f * (q.y - p.y), p.z + f * (q.z - p.z))

    def dist(a, b):
        return math.sqrt(sum((a[i] - b[i]) ** 2 for i in range(3)))

    def apart(start, stop, shift):
        """[mm] Largest distance between the tumour at the samples in [start, stop) and the
        tumour `shift` later (inf without any pair)."""
        worst, pairs = 0.0, 0
        for s in samples:
            if s["time"] < start - 1e-9:
                continue
            if s["time"] >= stop - 1e-9:
                break
            other = tumour_at(s["time"] + shift)
            if other:
                a = s["points"][tum]
                worst, pairs = max(worst, dist((a.x, a.y, a.z), other)), pairs + 1
        return 1e3 * worst if pairs else float("inf")

    row("cycle-to-cycle (tumour, after the first cycle)",
        apart(max(c0, t0 + period), float("inf"), -period), 0.0, 0.2, "mm")
    # The start: the tumour's positions one period apart in the first cycle.
    row("settling (tumour, first cycle against the second)",
        apart(times[0], times[0] + period, period), 0.0, 1.0, "mm")
    return rows


def write_csv(path, samples):
    y0 = samples[0]["body"].y
    v0 = samples[0]["lung_volume"]
    with open(path, "w") as f:
        f.write("time,amplitude,diaphragm_z,tumour_x,tumour_y,tumour_z,upper_z,"
                "body_anterior_rise,lung_volume_change\n")
        for s in samples:
            f.write("%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n" % (
                s["time"], s["amplitude"], s["diaphragm_z"], s["tumour"].x, s["tumour"].y,
                s["tumour"].z, s["upper"].z, y0 - s["body"].y, s["lung_volume"] - v0))


def main(argv):
    ap = argparse.ArgumentParser(description="scripts/demo's ROS client")
    ap.add_argument("--node", default="/organ_model")
    ap.add_argument("--cycles", type=float, default=3.0, help="breathing cycles to record")
    ap.add_argument("--period", type=float, default=4.0, help="[s] breathing period")
    ap.add_argument("--settle", type=float, default=4.0, help="[s] not analysed (first cycle)")
    ap.add_argument("--timeout", type=float, default=600.0, help="[s] wall-time limit")
    ap.add_argument("--csv", default="")
    ap.add_argument("--json", default="")
    a = ap.parse_args(rospy.myargv(argv)[1:])
    rospy.init_node("phantom_demo_client", anonymous=True, disable_signals=True)
    rec = Recorder(a.node)
    rospy.Subscriber(a.node + "/reconstruction_reports", ReconstructionReport, rec.on_report,
                     queue_size=20)
    rospy.Subscriber("/rosout_agg", Log, rec.on_rosout, queue_size=100)
    rospy.Subscriber(a.node + "/markers", MarkerArray, rec.on_markers, queue_size=2)
    rospy.Subscriber(a.node + "/state", OrganStateArray, rec.on_state, queue_size=50)
    deadline = time.monotonic() + a.timeout
    log("demo: waiting for %s to reconstruct every organ ..." % a.node)
    info_srv = rospy.ServiceProxy(a.node + "/get_model_info", GetModelInfo)
    t_start = time.monotonic()
    while True:
        if time.monotonic() > deadline:
            log("demo: the node did not come up within %.0f s" % a.timeout)
            return 1
        try:
            rospy.wait_for_service(a.node + "/get_model_info", timeout=2.0)
            info = info_srv("")
            if info.code == 0 and info.reports and all(r.particles > 0 for r in info.reports):
                break
        except (rospy.ROSException, rospy.ServiceException):
            pass
        log("  ... %.0f s" % (time.monotonic() - t_start))
        time.sleep(3.0)
    for r in info.reports:
        rec.on_report(r)
    # Back to rest (t = 0, end-exhale), then record.
    rospy.wait_for_service(a.node + "/reset", timeout=10.0)
    res = rospy.ServiceProxy(a.node + "/reset", Reset)()
    if res.code != 0:
        log("demo: ~reset failed: " + res.message)
        return 1
    rec.read_travel()
    rec.recording = True
    duration = a.cycles * a.period
    log("demo: breathing for %.1f s of simulated time (%.1f cycles of %.1f s) ..." %
        (duration, a.cycles, a.period))
    next_note = 0.0
    while not rospy.is_shutdown():
        if time.monotonic() > deadline:
            log("demo: time limit reached")
            break
        if rec.samples:
            t = rec.samples[-1]["time"]
            if t >= next_note:
                s = rec.samples[-1]
                log("  t = %5.2f s  a = %.2f  diaphragm z = %6.1f mm  tumour z = %6.1f mm  "
                    "lungs %.3f L" % (t, s["amplitude"], 1e3 * s["diaphragm_z"],
                                      1e3 * s["tumour"].z, 1e3 * s["lung_volume"]))
                next_note = t + 1.0
            if t >= duration:
                break
        time.sleep(0.05)
    if len(rec.samples) < 10:
        log("demo: too few state samples (%d)" % len(rec.samples))
        return 1
    summary = summarise(rec.samples, a.period, a.settle)
    wall = rec.last_wall - rec.t_wall0
    summary["real_time_factor"] = (rec.last_sim - rec.t_sim0) / wall if wall > 0 else 0.0
    summary["particles"] = dict(rec.samples[-1]["particles"])
    summary["reconstruction"] = {
        name: {"particles": r.particles, "coverage_max_mm": 1e3 * r.coverage_max,
               "coverage_p95_mm": 1e3 * r.coverage_p95, "outside": r.outside,
               "filled_fraction": r.filled_fraction, "seconds": r.seconds}
        for name, r in rec.reports.items()}
    try:
        summary["validation"] = validation_rows(rec.samples, a.period, a.settle)
    except (KeyError, RuntimeError, ValueError) as e:
        summary["validation_error"] = "missing %s" % (e,) if isinstance(e, KeyError) else str(e)
    print_summary(summary)
    if a.csv:
        write_csv(a.csv, rec.samples)
        log("demo: motion samples in " + a.csv)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(summary, f, indent=1, sort_keys=True)
    return 0


def print_summary(s):
    log("")
    log("==================== phantom summary (computed by the model) ====================")
    log("organ        particles  coverage max/p95 [mm]  outside  filled")
    for name, r in sorted(s["reconstruction"].items()):
        log("%-12s %9d  %8.1f / %-8.1f  %7d  %6.2f" % (
            name, s["particles"].get(name, r["particles"]), r["coverage_max_mm"],
            r["coverage_p95_mm"], r["outside"], r["filled_fraction"]))
    log("total particles: %d" % sum(s["particles"].values()))
    t = s["tumour_amplitude_mm"]
    log("tumour motion amplitude [mm]: LR %.1f  AP %.1f  SI %.1f" % (t[0], t[1], t[2]))
    log("diaphragm SI travel [mm]: %.1f  (tumour SI / diaphragm SI = %.2f)" % (
        s["diaphragm_amplitude_mm"], s["tumour_to_diaphragm"]))
    u = s["upper_amplitude_mm"]
    log("upper-lobe point amplitude [mm]: LR %.1f  AP %.1f  SI %.1f" % (u[0], u[1], u[2]))
    log("body surface anterior rise [mm]: %.1f" % s["body_anterior_rise_mm"])
    log("lung volume change per breath [L]: %.3f (max %.3f; lungs at start %.3f L)" % (
        s["lung_volume_change_l"], s["lung_volume_change_max_l"], s["lung_rest_volume_l"]))
    log("largest volume drift of the other organs: %.2f %% (%s)" % (
        100.0 * s["max_drift"], s["max_drift_organ"] or "-"))
    log("real-time factor (simulated s per wall s): %.2f" % s["real_time_factor"])
    log("cycles analysed: %d (%.1f s after the first %s)" % (
        s["cycles"], s["analysed_seconds"], "cycle"))
    if s.get("validation"):
        log("validation (docs/phantom.md):")
        for name, v, lo, hi, unit, met, detail in s["validation"]:
            log("  %s: %.2f %s  (band %g to %g)  %s%s" % (
                name, v, unit, lo, hi, "met" if met else "NOT MET",
                "  [%s]" % detail if detail else ""))
    elif s.get("validation_error"):
        log("validation table not computed: %s" % s["validation_error"])


if __name__ == "__main__":
    sys.exit(main(sys.argv))
