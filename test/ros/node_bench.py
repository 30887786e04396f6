#!/usr/bin/python3
"""Publishing benchmark of organ_model_node (prints figures, asserts nothing).

Starts its own ROS master on a free port, the node on a patient config (default
test/ros/bench_50k.yaml: about 50k particles), and node_bench_client (test/ros/node_bench_client.cpp),
which subscribes to every output (and ~targets), publishes respiration samples and prints the
achieved rates, the node's CPU use (per thread; the simulation thread is "pom_sim") and the latency
from a respiration sample's stamp to the first ~targets and the first ~state publication that
reflect it (median, p99).

  cmake --build build --target node_bench_client organ_model_node
  source build/devel/setup.bash
  test/ros/node_bench.py [--config FILE] [--rate HZ] [--seconds S] [--warmup S] [--real-time 0|1]
                         [--param name:=value ...]
"""
import argparse
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from node_processes import find, free_port, start_master, stop  # noqa: E402 (scripts/, by path)


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--config", default=os.path.join(here, "bench_50k.yaml"))
    ap.add_argument("--rate", type=float, default=30.0, help="node publish_rate [Hz]")
    ap.add_argument("--seconds", type=float, default=20.0, help="measuring window [s]")
    ap.add_argument("--warmup", type=float, default=5.0, help="[s] after the node is up")
    ap.add_argument("--sample-rate", type=float, default=25.0, help="respiration samples [Hz]")
    ap.add_argument("--real-time", type=int, default=1)
    ap.add_argument("--surfaces", type=int, default=1,
                    help="0: subscribe to ~particles and ~state only (no surfaces, no markers)")
    ap.add_argument("--param", action="append", default=[],
                    help="another node parameter, name:=value (repeatable), e.g. "
                         "marker_surface_resolution:=0")
    args = ap.parse_args()
    node_bin, client_bin = find("organ_model_node"), find("node_bench_client")
    if not node_bin or not client_bin:
        sys.exit("node_bench: build first: cmake --build build --target organ_model_node "
                 "node_bench_client; source build/devel/setup.bash")
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
    log_path = "/tmp/node_bench_%d.log" % port
    log = open(log_path, "w")
    procs = []
    try:
        procs.append(start_master(port, log, env))
        node = subprocess.Popen([node_bin, "__name:=organ_model",
                                 "_patient_config:=" + os.path.abspath(args.config),
                                 "_publish_rate:=%g" % args.rate,
                                 "_real_time:=%s" % ("true" if args.real_time else "false")] +
                                ["_" + p for p in args.param],
                                env=env, stdout=log, stderr=subprocess.STDOUT)
        procs.append(node)
        print("config %s, publish_rate %g Hz, %s%s (node log: %s)"
              % (os.path.basename(args.config), args.rate,
                 "real-time pacing" if args.real_time else "as fast as possible",
                 "".join(", " + p for p in args.param), log_path))
        sys.stdout.flush()
        client = subprocess.run([client_bin, "--pid", str(node.pid), "--seconds", str(args.seconds),
                                 "--warmup", str(args.warmup), "--sample-rate",
                                 str(args.sample_rate), "--surfaces", str(args.surfaces)], env=env)
        return client.returncode
    finally:
        stop(procs)


if __name__ == "__main__":
    sys.exit(main())
