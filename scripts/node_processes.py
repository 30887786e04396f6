"""The processes of a run of organ_model_node outside rostest, for the scripts that start their own
ROS master: scripts/soak_node.py, test/ros/node_bench.py and test/ros/marker_bytes.py. A free
port, the package's binaries, the master, and stopping them at the end.

Imported by path (the scripts run from scripts/ and test/ros/, by any working directory):
scripts/soak_node.py finds it beside itself; test/ros/*.py put ../../scripts on sys.path.
"""
import os
import signal
import socket
import subprocess
import time


def free_port():
    """A TCP port that is free at the time of the call (for the master)."""
    s = socket.socket()
    s.bind(("", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def find(binary):
    """The path of the package's executable `binary` in the sourced devel space (catkin_find),
    or None when it is not built or no devel space is sourced."""
    out = subprocess.run(["catkin_find", "--first-only", "particle_organ_model", binary],
                         capture_output=True, text=True).stdout.strip()
    return out if out and os.path.exists(out) else None


def start_master(port, log, env=None):
    """Starts `rosmaster --core` on `port`, its output to the file `log`, and waits until it
    answers (`rosparam list`; at most 10 s, then returns anyway). `env`: the environment of the
    master and of the probe (None: this process's, whose ROS_MASTER_URI must name `port`).
    @return its subprocess.Popen"""
    master = subprocess.Popen(["rosmaster", "--core", "-p", str(port)], env=env, stdout=log,
                              stderr=subprocess.STDOUT)
    for _ in range(100):  # bounded wait for the master
        if subprocess.run(["rosparam", "list"], env=env, capture_output=True).returncode == 0:
            break
        time.sleep(0.1)
    return master


def stop(procs):
    """SIGINT to every process of `procs`, the last started first; then waits up to 15 s for each,
    in the same order, and kills one that has not exited by then."""
    for p in reversed(procs):
        p.send_signal(signal.SIGINT)
    for p in reversed(procs):
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
