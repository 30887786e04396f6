#!/usr/bin/python3
"""Plot the breathing phantom's motion from the CSV written by scripts/demo_client.py (or by
`organ_tool phantom --simulate --csv FILE`).

    scripts/plot_motion.py MOTION.csv OUT.png [--title TEXT]

Top: superior-inferior position [mm, patient frame +z superior] against time of the diaphragm dome
(top of the right dome), the tumour centre (right lower lobe) and the upper-lobe tracked point.
Bottom: total lung volume change [L] and the anterior rise of the body surface [mm].
Right: the tumour's trajectory in the sagittal plane (AP against SI; inhale, the driver's
amplitude rising, in red and exhale in blue, apart where there is hysteresis), from the second
cycle on (the first settles the lungs).
Every value in the CSV was computed by the model; this script only draws it.
"""
import argparse
import csv
import sys

import matplotlib

matplotlib.use("Agg")  # headless
import matplotlib.pyplot as plt  # noqa: E402

REQUIRED = ["time", "diaphragm_z", "tumour_z"]


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"plot_motion: {path}: no data rows")
    missing = [c for c in REQUIRED if c not in rows[0]]
    if missing:
        raise SystemExit(f"plot_motion: {path}: missing columns {missing}")
    cols = {}
    for key in rows[0].keys():
        try:
            cols[key] = [float(r[key]) for r in rows]
        except (TypeError, ValueError):
            pass  # non-numeric column (none expected)
    return cols


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv")
    ap.add_argument("png")
    ap.add_argument("--title", default="Breathing thorax phantom (particle model, Lujan cos^2n driver)")
    a = ap.parse_args(argv)
    c = read_csv(a.csv)
    t = c["time"]
    mm = lambda v: [1000.0 * x for x in v]  # noqa: E731

    fig = plt.figure(figsize=(13, 6.5))
    grid = fig.add_gridspec(2, 2, width_ratios=[2.2, 1], height_ratios=[2, 1])
    ax1 = fig.add_subplot(grid[0, 0])
    ax2 = fig.add_subplot(grid[1, 0], sharex=ax1)
    if "tumour_y" in c:
        ax4 = fig.add_subplot(grid[:, 1])
        period = 4.0
        keep = [i for i, x in enumerate(t) if x >= period]
        if len(keep) < 2:
            keep = list(range(len(t)))
        ys = [1000.0 * c["tumour_y"][i] for i in keep]
        zs = [1000.0 * c["tumour_z"][i] for i in keep]
        if "amplitude" in c:
            # Inhale (the driver's amplitude rising) and exhale drawn apart, with an arrow on
            # each: the hysteresis loop and its direction.
            amp = [c["amplitude"][i] for i in keep]
            labelled = set()
            for k in range(len(keep) - 1):
                inhale = amp[k + 1] > amp[k]
                colour = "tab:red" if inhale else "tab:blue"
                name = "inhale" if inhale else "exhale"
                ax4.plot(ys[k:k + 2], zs[k:k + 2], color=colour, lw=1.8,
                         label=None if name in labelled else name)
                labelled.add(name)
            for inhale in (True, False):
                run = [k for k in range(len(keep) - 1) if (amp[k + 1] > amp[k]) == inhale]
                if run:
                    z_mid = 0.5 * (min(zs) + max(zs))  # the arrow half-way up the loop
                    k = min(run, key=lambda j: abs(zs[j] - z_mid))
                    ax4.annotate("", xy=(ys[k + 1], zs[k + 1]), xytext=(ys[k], zs[k]),
                                 arrowprops=dict(arrowstyle="-|>", lw=0, mutation_scale=18,
                                                 color="tab:red" if inhale else "tab:blue"))
        else:
            ax4.plot(ys, zs, color="tab:red", lw=1.5)
        ax4.plot(ys[:1], zs[:1], "o", color="black", ms=4, label="end-exhale (start)")
        ax4.set_xlabel("tumour AP position y [mm] (+ posterior)")
        ax4.set_ylabel("tumour SI position z [mm]")
        ax4.set_title("tumour trajectory (SI against AP): hysteresis loop", fontsize=10)
        ax4.grid(True, alpha=0.3)
        ax4.legend(loc="best", fontsize=8)
    ax1.plot(t, mm(c["diaphragm_z"]), color="tab:brown", lw=2, label="diaphragm dome (right)")
    ax1.plot(t, mm(c["tumour_z"]), color="tab:red", lw=2, label="tumour centre (right lower lobe)")
    if "upper_z" in c:
        ax1.plot(t, mm(c["upper_z"]), color="tab:blue", lw=1.5, ls="--",
                 label="tracked point, right upper lobe")
    ax1.set_ylabel("superior-inferior position z [mm]")
    ax1.grid(True, alpha=0.3)
    ax1.legend(loc="center right", fontsize=9)
    ax1.set_title(a.title, fontsize=11)

    if "lung_volume_change" in c:
        ax2.plot(t, [1000.0 * v for v in c["lung_volume_change"]], color="tab:green", lw=2,
                 label="lung volume change [L]")
    ax2.set_ylabel("lungs [L]", color="tab:green")
    ax2.grid(True, alpha=0.3)
    if "body_anterior_rise" in c:
        ax3 = ax2.twinx()
        ax3.plot(t, mm(c["body_anterior_rise"]), color="tab:purple", lw=1.5,
                 label="body surface anterior rise [mm]")
        ax3.set_ylabel("body surface rise [mm]", color="tab:purple")
        h1, l1 = ax2.get_legend_handles_labels()
        h2, l2 = ax3.get_legend_handles_labels()
        ax2.legend(h1 + h2, l1 + l2, loc="upper right", fontsize=9)
    ax2.set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(a.png, dpi=110)
    print(f"plot_motion: wrote {a.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
