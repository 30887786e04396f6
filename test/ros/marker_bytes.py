#!/usr/bin/python3
"""Byte size of one ~markers message of organ_model_node, per marker (prints figures, asserts
nothing).

Starts its own ROS master on a free port and the node on a patient config (default: the shipped
phantom, config/patients/phantom.yaml), subscribes to ~markers, waits --warmup seconds, and
serialises the next --frames messages: the whole message's size and, for the last one, each
marker's (namespace, id, type, points, bytes), largest first. Extra node parameters as
`--param name:=value` (repeatable), e.g. `--param marker_display_resolution:=0`.

  cmake --build build --target organ_model_node
  source build/devel/setup.bash
  test/ros/marker_bytes.py [--config FILE] [--warmup S] [--frames N] [--param k:=v ...]
"""
import argparse
import io
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from node_processes import find, free_port, start_master, stop  # noqa: E402 (scripts/, by path)

TYPES = {0: "ARROW", 1: "CUBE", 2: "SPHERE", 3: "CYLINDER", 4: "LINE_STRIP", 5: "LINE_LIST",
         6: "CUBE_LIST", 7: "SPHERE_LIST", 8: "POINTS", 9: "TEXT", 10: "MESH", 11: "TRIANGLE_LIST"}


def size_of(msg):
    buf = io.BytesIO()
    msg.serialize(buf)
    return len(buf.getvalue())


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--config",
                    default=os.path.join(here, "..", "..", "config", "patients", "phantom.yaml"))
    ap.add_argument("--warmup", type=float, default=3.0, help="[s] after the first message")
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--param", action="append", default=[], help="node parameter name:=value")
    ap.add_argument("--timeout", type=float, default=300.0, help="[s] for the first message")
    args = ap.parse_args()
    node_bin = find("organ_model_node")
    if not node_bin:
        sys.exit("marker_bytes: build first: cmake --build build --target organ_model_node; "
                 "source build/devel/setup.bash")
    port = free_port()
    os.environ["ROS_MASTER_URI"] = "http://localhost:%d" % port
    log_path = "/tmp/marker_bytes_%d.log" % port
    log = open(log_path, "w")
    procs = []
    try:
        procs.append(start_master(port, log))
        node = subprocess.Popen([node_bin, "__name:=organ_model",
                                 "_patient_config:=" + os.path.abspath(args.config)] +
                                ["_" + p for p in args.param], stdout=log, stderr=subprocess.STDOUT)
        procs.append(node)
        import rospy
        from visualization_msgs.msg import MarkerArray
        rospy.init_node("marker_bytes", anonymous=True, disable_signals=True)
        got = []
        first = []

        def callback(msg):
            if not first:
                first.append(time.time())
            elif time.time() - first[0] >= args.warmup and len(got) < args.frames:
                got.append(msg)

        rospy.Subscriber("/organ_model/markers", MarkerArray, callback, queue_size=1,
                         buff_size=1 << 26)
        start = time.time()
        while len(got) < args.frames:
            if node.poll() is not None:
                sys.exit("marker_bytes: the node exited (log: %s)" % log_path)
            if not first and time.time() - start > args.timeout:
                sys.exit("marker_bytes: no ~markers within %g s (log: %s)" % (args.timeout,
                                                                            log_path))
            time.sleep(0.05)
        sizes = [size_of(m) for m in got]
        print("config %s %s: ~markers message %s bytes (%d frames), %d markers"
              % (os.path.basename(args.config), " ".join(args.param),
                 " / ".join(str(s) for s in sizes), len(sizes), len(got[-1].markers)))
        rows = []
        for m in got[-1].markers:
            rows.append((size_of(m), m.ns, m.id, TYPES.get(m.type, str(m.type)), len(m.points)))
        rows.sort(reverse=True)
        print("%10s %8s  %-5s %-14s %s" % ("bytes", "points", "id", "type", "namespace"))
        for b, ns, i, t, n in rows:
            print("%10d %8d  %-5d %-14s %s" % (b, n, i, t, ns))
        return 0
    finally:
        stop(procs)


if __name__ == "__main__":
    sys.exit(main())
