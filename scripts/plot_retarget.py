#!/usr/bin/env python3
"""Plot the paper's Fig. 9 (Penco et al., RAM 2019) from a `locoman sim retarget` (or `locoman teleop`) output
folder: the retargeted and the stabilised CoM, and the ZMP without and with stabilisation inside the support
bounds, lateral (y) and fore-aft (x), over time. Reads DIR/sim.csv and, when present, DIR/support.csv (the bounds
of the stabiliser's support polygon). Usage: plot_retarget.py DIR [--out FILE.png]. Needs matplotlib and pandas."""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402


def load(directory):
    sim = pd.read_csv(os.path.join(directory, "sim.csv"))
    support_file = os.path.join(directory, "support.csv")
    support = pd.read_csv(support_file) if os.path.isfile(support_file) else None
    return sim, support


def plot(directory, out):
    sim, support = load(directory)
    t = sim["t"]
    fig, axes = plt.subplots(2, 2, figsize=(13, 8), sharex=True)
    for col, axis in enumerate(("y", "x")):
        com_ax, zmp_ax = axes[0][col], axes[1][col]
        com_ax.plot(t, sim["com_retarget_" + axis], color="tab:orange", linewidth=1.2, label="retargeted CoM")
        com_ax.plot(t, sim["com_ref_" + axis], color="tab:blue", linewidth=1.2, label="stabilised CoM (command)")
        com_ax.plot(t, sim["com_" + axis], color="k", linewidth=0.8, linestyle="--", label="measured CoM")
        com_ax.set_ylabel("CoM %s [m]" % axis)
        com_ax.legend(loc="best", fontsize=8)
        com_ax.set_title("CoM %s: retargeted and stabilised" % axis)
        zmp_ax.plot(t, sim["zmp_unstabilised_" + axis], color="tab:orange", linewidth=1.0,
                    label="ZMP without stabilisation (LIP of the retargeted CoM)")
        zmp_ax.plot(t, sim["zmp_ref_" + axis], color="tab:blue", linewidth=1.0, label="ZMP with stabilisation")
        zmp_ax.plot(t, sim["zmp_" + axis], color="k", linewidth=0.6, alpha=0.6, label="measured ZMP")
        if support is not None:
            zmp_ax.plot(support["t"], support["support_min_" + axis], color="tab:red", linewidth=1.0,
                        linestyle=":", label="support bounds")
            zmp_ax.plot(support["t"], support["support_max_" + axis], color="tab:red", linewidth=1.0, linestyle=":")
        zmp_ax.set_ylabel("ZMP %s [m]" % axis)
        zmp_ax.set_xlabel("t [s]")
        zmp_ax.legend(loc="best", fontsize=8)
        zmp_ax.set_title("ZMP %s without and with stabilisation" % axis)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("dir")
    p.add_argument("--out", default=None)
    a = p.parse_args()
    if not os.path.isfile(os.path.join(a.dir, "sim.csv")):
        sys.exit("plot_retarget.py: no sim.csv in " + a.dir)
    print(plot(a.dir, a.out or os.path.join(a.dir, "retarget.png")))


if __name__ == "__main__":
    main()
