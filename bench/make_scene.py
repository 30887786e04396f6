#!/usr/bin/python3
"""Scenes of ./scripts/bench (docs/bench.md), written to stdout or --out.

  make_scene.py drop --mesh FILE [--units mm] --radius R [--method explicit|xpbd] [--dt S]
                [--duration S] [--gap G] [--threads T] [--interval S]
      a spring organ filled with an fcc lattice of radius R (the material of
      config/scenarios/breathing.yaml scaled to R), its lowest point G (5 mm) above a static box
      (the table), under gravity: the organ of the Bullet comparison.
  make_scene.py breathing --radius R [--method ...] [--dt S] [--duration S] [--threads T]
      config/scenarios/breathing.yaml (a spring ellipsoid between a Lujan-driven diaphragm and a
      wall) at skin radius R, the same material scaled.

--method explicit (default) is the World's semi-implicit Euler step; xpbd selects
`integrator.method: xpbd`. --dt defaults to the material's explicit step (2e-4 s x R / 4 mm), or
1/60 s for xpbd (with the volume term, bulk_modulus 1 MPa).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kind", choices=["drop", "breathing"])
    p.add_argument("--mesh")
    p.add_argument("--units", default="mm", choices=["mm", "cm", "m"])
    p.add_argument("--radius", type=float, required=True, help="skin radius [m]")
    p.add_argument("--method", default="explicit", choices=sorted(benchlib.METHODS))
    p.add_argument("--dt", type=float)
    p.add_argument("--duration", type=float, default=1.0)
    p.add_argument("--gap", type=float, default=0.005)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--interval", type=float, default=0.05)
    p.add_argument("--out")
    a = p.parse_args()
    if a.kind == "drop":
        if not a.mesh:
            p.error("drop needs --mesh")
        text = benchlib.drop_scene(a.mesh, a.units, a.radius, a.method, a.dt, a.duration, a.gap,
                                   a.threads, a.interval)
    else:
        text = benchlib.breathing_scene(a.radius, a.method, a.dt, a.duration, a.threads, a.interval)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
