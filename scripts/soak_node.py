#!/usr/bin/python3
"""Soak of organ_model_node (run by `./scripts/soak --node`, not part of ./scripts/test).

Starts its own ROS master on a free port and the real node on a patient config (default
config/patients/phantom.yaml) in real time, switches it to live respiration
(~set_respiration {model: live}) and publishes samples on ~respiration_signal at 25 Hz (a
cos^2 of period 4 s) for WALL_SECONDS. Meanwhile it samples the node's resident memory (VmRSS of
/proc/PID/status) every few seconds and counts ~state messages per window. At the end it prints
the RSS at 10 % of the run and at the end, the growth between them, the ~state rate of every
window against the configured ~publish_rate, and whether the simulated time kept advancing and
the state kept following the samples.

Exit status 1 when the RSS grows by more than --max-growth (default 10 %) from 10 % of the run
to the end, a window's ~state rate is more than 10 % below the configured rate, the simulated
time stops, the node dies, or ~state reflects no sample after the start.

  source build/devel/setup.bash
  scripts/soak_node.py [--seconds S] [--config FILE] [--rate HZ] [--rss-every S] [--window S]
"""
import argparse
import math
import os
import subprocess
import sys
import threading
import time

from node_processes import find, free_port, start_master, stop  # beside this script


def rss_kb(pid):
    try:
        with open("/proc/%d/status" % pid) as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seconds", type=float, default=3600.0, help="wall time of the soak [s]")
    ap.add_argument("--config", default=os.path.join(root, "config/patients/phantom.yaml"))
    ap.add_argument("--rate", type=float, default=30.0, help="node ~publish_rate [Hz]")
    ap.add_argument("--sample-rate", type=float, default=25.0, help="respiration samples [Hz]")
    ap.add_argument("--rss-every", type=float, default=5.0, help="RSS sampling period [s]")
    ap.add_argument("--window", type=float, default=60.0, help="~state rate window [s]")
    ap.add_argument("--max-growth", type=float, default=10.0, help="[%%] allowed RSS growth")
    ap.add_argument("--out", default=os.path.join(root, "build/soak"), help="output directory")
    args = ap.parse_args()
    node_bin = find("organ_model_node")
    if not node_bin:
        sys.exit("soak_node: build first: cmake --build build --target organ_model_node "
                 "particle_organ_model_generate_messages_py; source build/devel/setup.bash")
    os.makedirs(args.out, exist_ok=True)
    port = free_port()
    os.environ["ROS_MASTER_URI"] = "http://localhost:%d" % port
    log_path = os.path.join(args.out, "node_soak.log")
    log = open(log_path, "w")
    procs = []
    try:
        procs.append(start_master(port, log))
        node = subprocess.Popen([node_bin, "__name:=organ_model",
                                 "_patient_config:=" + os.path.abspath(args.config),
                                 "_publish_rate:=%g" % args.rate, "_real_time:=true"],
                                stdout=log, stderr=subprocess.STDOUT)
        procs.append(node)
        return soak(args, node, log_path)
    finally:
        stop(procs)


def soak(args, node, log_path):
    import rospy
    from particle_organ_model.msg import OrganStateArray, RespirationSample
    from particle_organ_model.srv import SetRespiration

    rospy.init_node("soak_node", anonymous=True, disable_signals=True)
    lock = threading.Lock()
    st = {"count": 0, "sim_time": None, "stamp": None, "particles": 0}

    def on_state(m):
        with lock:
            st["count"] += 1
            st["sim_time"] = m.sim_time
            st["stamp"] = m.respiration_stamp.to_sec()
            st["particles"] = sum(o.particles for o in m.organs)

    rospy.Subscriber("/organ_model/state", OrganStateArray, on_state, queue_size=50)
    pub = rospy.Publisher("/organ_model/respiration_signal", RespirationSample, queue_size=10)
    rospy.wait_for_service("/organ_model/set_respiration", timeout=600)
    deadline = time.time() + 600
    while time.time() < deadline and node.poll() is None:
        with lock:
            if st["particles"] > 0:
                break
        time.sleep(0.2)
    set_resp = rospy.ServiceProxy("/organ_model/set_respiration", SetRespiration)
    r = set_resp("{model: live}")
    if r.code != 0:
        print("soak_node: ~set_respiration refused: %s" % r.message)
        return 1
    stop = threading.Event()

    def breathe():
        t0 = time.time()
        k = 0
        while not stop.is_set():
            k += 1
            s = RespirationSample()
            s.header.stamp = rospy.Time.now()
            t = time.time() - t0
            s.amplitude = 0.5 - 0.5 * math.cos(2.0 * math.pi * t / 4.0)
            pub.publish(s)
            wait = t0 + k / args.sample_rate - time.time()
            if wait > 0:
                time.sleep(wait)

    breather = threading.Thread(target=breathe)
    breather.start()
    rss_path = os.path.join(args.out, "node_rss.txt")
    rss = []      # (elapsed s, kB)
    windows = []  # (elapsed end s, state Hz, sim_time advance s)
    print("soak_node: %s, %d particles, publish_rate %g Hz, %g s of live respiration at %g Hz "
          "(node log %s, RSS in %s)" % (os.path.basename(args.config), st["particles"], args.rate,
                                        args.seconds, args.sample_rate, log_path, rss_path))
    sys.stdout.flush()
    start = time.time()
    with lock:
        w_count, w_sim, stamp0 = st["count"], st["sim_time"], st["stamp"]
    w_start = start
    next_rss = start
    died = False
    with open(rss_path, "w") as rf:
        while time.time() - start < args.seconds:
            now = time.time()
            if node.poll() is not None:
                died = True
                break
            if now >= next_rss:
                kb = rss_kb(node.pid)
                if kb is not None:
                    rss.append((now - start, kb))
                    rf.write("%.1f %d\n" % (now - start, kb))
                    rf.flush()
                next_rss += args.rss_every
            if now - w_start >= args.window:
                with lock:
                    c, s = st["count"], st["sim_time"]
                windows.append((now - start, (c - w_count) / (now - w_start), s - w_sim))
                print("soak_node: %6.0f s: ~state %.2f Hz, simulated +%.2f s, RSS %d kB"
                      % (now - start, windows[-1][1], windows[-1][2], rss[-1][1] if rss else 0))
                sys.stdout.flush()
                w_count, w_sim, w_start = c, s, now
            time.sleep(0.2)
    stop.set()
    breather.join()
    elapsed = time.time() - start
    with lock:
        stamp1 = st["stamp"]
    if died:
        print("soak_node: the node died after %.0f s (exit %s); log %s"
              % (elapsed, node.returncode, log_path))
        return 1
    if not rss or not windows:
        print("soak_node: too short to measure (%.0f s)" % elapsed)
        return 1
    at10 = min(rss, key=lambda x: abs(x[0] - 0.1 * elapsed))
    last = rss[-1]
    growth = 100.0 * (last[1] - at10[1]) / at10[1]
    rates = [w[1] for w in windows]
    low = [w for w in windows if w[1] < 0.9 * args.rate]
    stalled = [w for w in windows if not w[2] > 0.0]
    following = stamp1 is not None and (stamp0 is None or stamp1 > stamp0)
    print("soak_node: ran %.0f s (%.2f h) of wall time" % (elapsed, elapsed / 3600.0))
    print("soak_node: RSS %d kB at %.0f s (10 %% of the run), %d kB at the end (%.0f s): "
          "growth %+.2f %%; min %d kB, max %d kB over %d samples"
          % (at10[1], at10[0], last[1], last[0], growth, min(r[1] for r in rss),
             max(r[1] for r in rss), len(rss)))
    print("soak_node: ~state rate per %g s window: min %.2f, median %.2f, max %.2f Hz "
          "(configured %g); %d of %d windows more than 10 %% below"
          % (args.window, min(rates), sorted(rates)[len(rates) // 2], max(rates), args.rate,
             len(low), len(windows)))
    print("soak_node: simulated time advanced in %d of %d windows; respiration_stamp %s"
          % (len(windows) - len(stalled), len(windows),
             "followed the samples" if following else "did NOT follow the samples"))
    ok = growth <= args.max_growth and not low and not stalled and following
    print("soak_node: %s" % ("ok" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
