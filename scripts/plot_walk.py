#!/usr/bin/env python3
"""Plot a `locoman sim walk` output folder: desired and measured CoM and ZMP over the footsteps (top), and the same
against time (bottom), with the fall marked. Usage: plot_walk.py DIR [--out FILE.png]. Needs matplotlib and pandas."""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from plot_gait import footprint  # noqa: E402  (same folder)


def plot(directory, out, sole=(0.195, 0.095, 0.0315, 0.004)):
    sim = pd.read_csv(os.path.join(directory, "sim.csv"))
    steps = pd.read_csv(os.path.join(directory, "footsteps.csv"))
    fig, axes = plt.subplots(3, 1, figsize=(10, 11), gridspec_kw={"height_ratios": [2, 1, 1]})
    top, mid, bottom = axes
    for _, f in steps.iterrows():
        side = 1.0 if f["side"] == "left" else -1.0
        footprint(top, f["x"], f["y"], f["theta"], sole[0], sole[1], sole[2], side * sole[3], "0.6")
    top.plot(sim["zmp_ref_x"], sim["zmp_ref_y"], color="tab:red", linewidth=1.0, label="ZMP desired")
    top.plot(sim["zmp_x"], sim["zmp_y"], color="tab:orange", linewidth=0.5, alpha=0.7, label="ZMP measured")
    top.plot(sim["com_ref_x"], sim["com_ref_y"], color="tab:blue", linewidth=1.5, label="CoM desired")
    top.plot(sim["com_x"], sim["com_y"], color="tab:cyan", linewidth=1.0, linestyle="--", label="CoM measured")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.legend(loc="best")
    fell = sim[sim["fallen"] == 1]
    title = "locoman sim walk: CoM and ZMP over the footsteps (grey: planned soles)"
    if len(fell):
        title += f" - fell at t = {fell['t'].iloc[0]:.2f} s"
    top.set_title(title)
    for ax, axis in ((mid, "x"), (bottom, "y")):
        ax.plot(sim["t"], sim[f"com_ref_{axis}"], color="tab:blue", label=f"CoM {axis} desired")
        ax.plot(sim["t"], sim[f"com_{axis}"], color="tab:cyan", linestyle="--", label=f"CoM {axis} measured")
        ax.plot(sim["t"], sim[f"zmp_ref_{axis}"], color="tab:red", linewidth=0.8, label=f"ZMP {axis} desired")
        ax.plot(sim["t"], sim[f"zmp_{axis}"], color="tab:orange", linewidth=0.5, alpha=0.7,
                label=f"ZMP {axis} measured")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{axis} [m]")
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("directory")
    p.add_argument("--out", default=None, help="PNG file (default DIR/walk.png)")
    a = p.parse_args()
    for name in ("sim.csv", "footsteps.csv"):
        if not os.path.exists(os.path.join(a.directory, name)):
            sys.exit(f"plot_walk.py: {a.directory}/{name} not found (expected the output of `locoman sim walk`)")
    out = plot(a.directory, a.out or os.path.join(a.directory, "walk.png"))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
