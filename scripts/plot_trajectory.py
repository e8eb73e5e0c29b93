#!/usr/bin/env python3
"""Plot a pre-optimised trajectory folder (`locoman optimise` output): the CoM and ZMP over the soles (top view),
CoM and ZMP against time, the vertical contact forces per body, and the leg and torso joint angles. Usage:
plot_trajectory.py DIR [--out FILE.png]. Needs matplotlib and pandas. Reads DIR/trajectory.csv (its comment header
names the phases)."""
import argparse
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from plot_gait import footprint  # noqa: E402  (same folder)


def read(directory):
    path = os.path.join(directory, "trajectory.csv")
    header = {}
    points = []
    with open(path) as f:
        for line in f:
            if not line.startswith("# "):
                break
            key, _, value = line[2:].strip().partition(": ")
            if key == "contact_point":
                name, group, *_ = value.split()
                points.append((name, group))
            else:
                header[key] = value
    data = pd.read_csv(path, comment="#")
    return header, points, data


def yaw(qx, qy, qz, qw):
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def plot(directory, out, sole=(0.195, 0.095, 0.0315, 0.004)):
    header, points, d = read(directory)
    fig = plt.figure(figsize=(12, 12))
    grid = fig.add_gridspec(3, 2, height_ratios=[1.3, 1, 1])
    top = fig.add_subplot(grid[0, :])
    com_t = fig.add_subplot(grid[1, 0])
    force = fig.add_subplot(grid[1, 1])
    legs = fig.add_subplot(grid[2, 0])
    upper = fig.add_subplot(grid[2, 1])
    # Soles at every distinct contact pose (grey), the swing path, CoM and ZMP.
    for side, sign in (("left", 1.0), ("right", -1.0)):
        c = d[d[f"{side}_contact"] == 1]
        seen = set()
        for _, r in c.iterrows():
            key = (round(r[f"{side}_sole_x"], 3), round(r[f"{side}_sole_y"], 3))
            if key in seen:
                continue
            seen.add(key)
            th = yaw(r[f"{side}_sole_qx"], r[f"{side}_sole_qy"], r[f"{side}_sole_qz"], r[f"{side}_sole_qw"])
            footprint(top, r[f"{side}_sole_x"], r[f"{side}_sole_y"], th, sole[0], sole[1], sole[2], sign * sole[3], "0.6")
        top.plot(d[f"{side}_sole_x"], d[f"{side}_sole_y"], linewidth=0.8, linestyle=":", label=f"{side} sole")
    top.plot(d["com_x"], d["com_y"], color="tab:blue", linewidth=1.5, label="CoM")
    top.plot(d["zmp_x"], d["zmp_y"], color="tab:red", linewidth=1.0, label="ZMP (model)")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.legend(loc="best", fontsize=8)
    top.set_title(f"{header.get('motion', '?')}: CoM and ZMP over the soles (grey: contact poses)")
    # Phase boundaries.
    changes = d.index[d["phase"].diff().fillna(0) != 0]
    for ax in (com_t, force, legs, upper):
        for i in changes:
            ax.axvline(d["t"][i], color="0.8", linewidth=0.8)
        ax.set_xlabel("t [s]")
    for axis, color in (("x", "tab:blue"), ("y", "tab:orange"), ("z", "tab:green")):
        com_t.plot(d["t"], d[f"com_{axis}"], color=color, label=f"CoM {axis}")
    for axis, color in (("x", "tab:blue"), ("y", "tab:orange")):
        com_t.plot(d["t"], d[f"zmp_{axis}"], color=color, linestyle="--", linewidth=0.8, label=f"ZMP {axis}")
    com_t.set_ylabel("[m]")
    com_t.legend(loc="best", fontsize=7)
    groups = {}
    for name, group in points:
        groups.setdefault(group, []).append(name)
    for group, names in groups.items():
        total = sum(d[f"f_{n}_z"] for n in names)
        force.plot(d["t"], total, label=f"{group} f_z")
    force.set_ylabel("vertical force [N]")
    force.legend(loc="best", fontsize=8)
    for prefix, ax in (("l_", legs), ("r_", legs)):
        for j in ("hip_pitch", "hip_roll", "knee", "ankle_pitch", "ankle_roll"):
            col = f"q_{prefix}{j}"
            if col in d:
                ax.plot(d["t"], d[col], linewidth=0.8, linestyle="-" if prefix == "l_" else "--", label=col[2:])
    legs.set_ylabel("leg joints [rad]")
    legs.legend(loc="best", fontsize=6, ncol=2)
    for col in [c for c in d.columns if c.startswith("q_") and ("torso" in c or c.endswith("shoulder_pitch") or c.endswith("elbow"))]:
        upper.plot(d["t"], d[col], linewidth=0.8, label=col[2:])
    upper.set_ylabel("torso and arm joints [rad]")
    upper.legend(loc="best", fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("directory")
    p.add_argument("--out", default=None, help="PNG file (default DIR/trajectory.png)")
    a = p.parse_args()
    if not os.path.exists(os.path.join(a.directory, "trajectory.csv")):
        sys.exit(f"plot_trajectory.py: {a.directory}/trajectory.csv not found (expected `locoman optimise` output)")
    out = plot(a.directory, a.out or os.path.join(a.directory, "trajectory.png"))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
