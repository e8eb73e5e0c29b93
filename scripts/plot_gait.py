#!/usr/bin/env python3
"""Plot the CoM and ZMP trajectories of a `locoman gait` (or `locoman sim walk`) output folder over its footsteps,
as in Fig. 8 of Penco et al. (RAM 2019). Usage: plot_gait.py DIR [--out FILE.png]. Needs matplotlib and pandas."""
import argparse
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402


def footprint(ax, x, y, theta, length, width, dx, dy, color):
    c, s = math.cos(theta), math.sin(theta)
    corners = [(-length / 2, -width / 2), (length / 2, -width / 2), (length / 2, width / 2), (-length / 2, width / 2)]
    pts = [(x + c * (px + dx) - s * (py + dy), y + s * (px + dx) + c * (py + dy)) for px, py in corners]
    pts.append(pts[0])
    ax.plot([p[0] for p in pts], [p[1] for p in pts], color=color, linewidth=0.8)


def plot(directory, out, sole=(0.195, 0.095, 0.0315, 0.004), zmp_box=(0.06, 0.04)):
    com = pd.read_csv(os.path.join(directory, "com.csv"))
    steps = pd.read_csv(os.path.join(directory, "footsteps.csv"))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 9), gridspec_kw={"height_ratios": [2, 1]})
    for _, f in steps.iterrows():
        side = 1.0 if f["side"] == "left" else -1.0
        footprint(top, f["x"], f["y"], f["theta"], sole[0], sole[1], sole[2], side * sole[3], "0.6")
        footprint(top, f["x"], f["y"], f["theta"], zmp_box[0], zmp_box[1], 0.0, 0.0, "tab:green")
    top.plot(com["zmp_x"], com["zmp_y"], color="tab:red", linewidth=1.0, label="ZMP")
    top.plot(com["com_x"], com["com_y"], color="tab:blue", linewidth=1.5, label="CoM")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.legend(loc="best")
    top.set_title("CoM and ZMP over the footsteps (grey: soles, green: ZMP boxes)")
    bottom.plot(com["t"], com["com_y"], color="tab:blue", label="CoM y")
    bottom.plot(com["t"], com["zmp_y"], color="tab:red", label="ZMP y")
    bottom.set_xlabel("t [s]")
    bottom.set_ylabel("y [m]")
    bottom.legend(loc="best")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("dir")
    p.add_argument("--out", default=None)
    a = p.parse_args()
    out = a.out or os.path.join(a.dir, "gait.png")
    if not os.path.isfile(os.path.join(a.dir, "com.csv")):
        sys.exit("plot_gait.py: no com.csv in " + a.dir)
    print(plot(a.dir, out))


if __name__ == "__main__":
    main()
