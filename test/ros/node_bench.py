#!/usr/bin/python3
"""Publishing benchmark of organ_model_node (never a test: it prints figures, asserts nothing).

Starts its own roscore on a free port and the node on a patient config (default
test/ros/bench_50k.yaml, about 50k particles), subscribes to ~particles, ~markers, ~surfaces and
~state, publishes ~respiration_signal samples, and reports over the measuring window:
  - the achieved rate of each topic [Hz] and its size [MB/s];
  - the node's CPU use [% of one core], in all and per thread (the simulation thread is
    "pom_sim"), from /proc;
  - the latency from a respiration sample's stamp to the ~state publication that reflects it
    (OrganStateArray.respiration_stamp): at the subscriber (arrival - sample stamp) and in the node
    (header.stamp - sample stamp), median and 99th percentile [ms].

  test/ros/node_bench.py [--config FILE] [--rate HZ] [--seconds S] [--sample-rate HZ] [--real-time 0|1]
"""
import argparse
import os
import signal
import socket
import subprocess
import sys
import threading
import time


def free_port():
    s = socket.socket()
    s.bind(("", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def cpu_ticks(pid):
    """utime + stime of the process, and per thread {name: ticks}."""
    with open("/proc/%d/stat" % pid) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    total = int(fields[11]) + int(fields[12])
    threads = {}
    for tid in os.listdir("/proc/%d/task" % pid):
        try:
            with open("/proc/%d/task/%s/comm" % (pid, tid)) as f:
                name = f.read().strip()
            with open("/proc/%d/task/%s/stat" % (pid, tid)) as f:
                tf = f.read().rsplit(")", 1)[1].split()
            threads[name] = threads.get(name, 0) + int(tf[11]) + int(tf[12])
        except OSError:
            pass
    return total, threads


def percentile(values, q):
    if not values:
        return float("nan")
    v = sorted(values)
    k = min(len(v) - 1, max(0, int(round(q / 100.0 * (len(v) - 1)))))
    return v[k]


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--config", default=os.path.join(here, "bench_50k.yaml"))
    ap.add_argument("--rate", type=float, default=30.0, help="node publish_rate [Hz]")
    ap.add_argument("--seconds", type=float, default=20.0, help="measuring window [s]")
    ap.add_argument("--warmup", type=float, default=5.0, help="[s] before measuring")
    ap.add_argument("--sample-rate", type=float, default=25.0, help="respiration samples [Hz]")
    ap.add_argument("--real-time", type=int, default=1)
    ap.add_argument("--node", default=None, help="path of organ_model_node (default: rospack)")
    args = ap.parse_args()

    node_bin = args.node
    if node_bin is None:
        prefix = subprocess.run(["catkin_find", "--first-only", "particle_organ_model",
                                 "organ_model_node"], capture_output=True, text=True).stdout.strip()
        node_bin = prefix
    if not node_bin or not os.path.exists(node_bin):
        sys.exit("node_bench: organ_model_node not found (source devel/setup.bash, or --node PATH)")

    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
    os.environ["ROS_MASTER_URI"] = env["ROS_MASTER_URI"]
    procs = []
    log = open("/tmp/node_bench_%d.log" % port, "w")
    try:
        procs.append(subprocess.Popen(["rosmaster", "--core", "-p", str(port)], env=env,
                                      stdout=log, stderr=subprocess.STDOUT))
        time.sleep(1.0)
        node = subprocess.Popen([node_bin, "__name:=organ_model",
                                 "_patient_config:=" + os.path.abspath(args.config),
                                 "_publish_rate:=%g" % args.rate,
                                 "_real_time:=%s" % ("true" if args.real_time else "false")],
                                env=env, stdout=log, stderr=subprocess.STDOUT)
        procs.append(node)
        run(args, node, log.name)
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGINT)
        for p in reversed(procs):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


def run(args, node, log_name):
    import rospy
    from particle_organ_model.msg import OrganStateArray, RespirationSample

    rospy.init_node("node_bench", anonymous=True, disable_signals=True)
    lock = threading.Lock()
    counts = {}
    sizes = {}
    measuring = [False]
    lat_arrival = []
    lat_node = []
    last_stamp = [None]
    particles = [0]

    def counter(topic):
        def cb(msg):
            if not measuring[0]:
                return
            with lock:
                counts[topic] = counts.get(topic, 0) + 1
                sizes[topic] = sizes.get(topic, 0) + len(msg._buff)
        return cb

    def on_state(msg):
        now = rospy.Time.now()
        particles[0] = sum(o.particles for o in msg.organs)
        if not measuring[0]:
            return
        with lock:
            counts["state"] = counts.get("state", 0) + 1
            s = msg.respiration_stamp
            if s.to_sec() > 0 and s != last_stamp[0]:
                last_stamp[0] = s
                lat_arrival.append((now - s).to_sec() * 1e3)
                lat_node.append((msg.header.stamp - s).to_sec() * 1e3)

    subs = [rospy.Subscriber("/organ_model/" + t, rospy.AnyMsg, counter(t), queue_size=2,
                             buff_size=1 << 26) for t in ("particles", "markers", "surfaces")]
    subs.append(rospy.Subscriber("/organ_model/state", OrganStateArray, on_state, queue_size=10,
                                 tcp_nodelay=True))
    pub = rospy.Publisher("/organ_model/respiration_signal", RespirationSample, queue_size=10,
                          tcp_nodelay=True)
    # Wait for the node to come up (reconstruction at start may take a while).
    deadline = time.time() + 600
    while particles[0] == 0 and time.time() < deadline:
        if node.poll() is not None:
            sys.exit("node_bench: the node exited (see %s)" % log_name)
        time.sleep(0.2)
    print("node up: %d particles" % particles[0])

    stop = [False]

    def breathe():
        t0 = time.time()
        period = 1.0 / args.sample_rate
        k = 0
        while not stop[0]:
            m = RespirationSample()
            m.header.stamp = rospy.Time.now()
            m.amplitude = 0.5 - 0.5 * __import__("math").cos(2 * 3.141592653589793 * (time.time() - t0) / 4.0)
            pub.publish(m)
            k += 1
            time.sleep(max(0.0, t0 + k * period - time.time()))

    th = threading.Thread(target=breathe, daemon=True)
    th.start()
    time.sleep(args.warmup)
    c0, th0 = cpu_ticks(node.pid)
    w0 = time.time()
    measuring[0] = True
    time.sleep(args.seconds)
    measuring[0] = False
    wall = time.time() - w0
    c1, th1 = cpu_ticks(node.pid)
    stop[0] = True
    hz = os.sysconf("SC_CLK_TCK")

    print("config: %s, publish_rate %.1f Hz, %s, %d particles, window %.1f s"
          % (os.path.basename(args.config), args.rate,
             "real time" if args.real_time else "as fast as possible", particles[0], wall))
    for t in ("particles", "markers", "surfaces", "state"):
        n = counts.get(t, 0)
        mb = sizes.get(t, 0) / 1e6 / wall
        print("  %-10s %6.1f Hz  %7.1f MB/s" % (t, n / wall, mb) if t != "state"
              else "  %-10s %6.1f Hz" % (t, n / wall))
    print("  node CPU  %6.1f %% of one core in all" % (100.0 * (c1 - c0) / hz / wall))
    for name in sorted(th1):
        d = th1[name] - th0.get(name, 0)
        if d > 0:
            print("    thread %-16s %6.1f %%" % (name, 100.0 * d / hz / wall))
    print("  respiration sample -> ~state reflecting it (%d samples):" % len(lat_arrival))
    print("    at the subscriber: median %.1f ms, p99 %.1f ms"
          % (percentile(lat_arrival, 50), percentile(lat_arrival, 99)))
    print("    in the node (header.stamp): median %.1f ms, p99 %.1f ms"
          % (percentile(lat_node, 50), percentile(lat_node, 99)))
    rospy.signal_shutdown("done")


if __name__ == "__main__":
    main()
