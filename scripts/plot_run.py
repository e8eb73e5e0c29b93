#!/usr/bin/env python3
"""Plot a `locoman run` output folder (the multi-mode runtime in closed loop, e.g. the paper's box pick-up): the
modes over time (the switches' blends hatched), the CoM and ZMP along x and y against their references (the paper's
Figs. 8 and 9), the waist drop and the CoM height, the box's lift with the grip, and a top view of the feet, the CoM
and the ZMP. Writes DIR/run.png. Usage: plot_run.py DIR [--out FILE.png]. Needs matplotlib and pandas."""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

MODE_COLOURS = {"standing": "0.85", "walking": "tab:blue", "playback": "tab:purple", "low_level": "tab:green"}


def mode_spans(sim):
    """(mode, t_begin, t_end) runs of the `mode` column."""
    spans = []
    modes = sim["mode"].tolist()
    t = sim["t"].tolist()
    begin = 0
    for i in range(1, len(modes) + 1):
        if i == len(modes) or modes[i] != modes[begin]:
            spans.append((modes[begin], t[begin], t[i - 1]))
            begin = i
    return spans


def shade(ax, sim, spans):
    for mode, a, b in spans:
        ax.axvspan(a, b, color=MODE_COLOURS.get(mode, "0.7"), alpha=0.12, linewidth=0)
    if "switching" in sim:
        blend = sim["switching"] == 1
        ax.fill_between(sim["t"], 0, 1, where=blend, transform=ax.get_xaxis_transform(), color="none",
                        hatch="//", edgecolor="0.6", linewidth=0)


def plot(directory, out):
    sim = pd.read_csv(os.path.join(directory, "sim.csv"))
    spans = mode_spans(sim)
    fig, axes = plt.subplots(5, 1, figsize=(11, 15), gridspec_kw={"height_ratios": [0.5, 1, 1, 1, 1.6]})
    timeline, xs, ys, heights, top = axes

    for mode, a, b in spans:
        timeline.barh(0, b - a, left=a, color=MODE_COLOURS.get(mode, "0.7"), edgecolor="k", linewidth=0.5)
        if b - a > 1.0:
            timeline.text(0.5 * (a + b), 0, mode.replace("_", "-"), ha="center", va="center", fontsize=8)
    timeline.set_yticks([])
    timeline.set_xlim(sim["t"].iloc[0], sim["t"].iloc[-1])
    timeline.set_title(f"{os.path.basename(os.path.normpath(directory))}: modes (blends hatched below)")

    for ax, c in ((xs, "x"), (ys, "y")):
        shade(ax, sim, spans)
        ax.plot(sim["t"], sim[f"zmp_ref_{c}"], color="tab:red", linewidth=1.0, label="ZMP reference")
        ax.plot(sim["t"], sim[f"zmp_{c}"], color="tab:orange", linewidth=0.5, alpha=0.7, label="ZMP measured")
        ax.plot(sim["t"], sim[f"com_ref_{c}"], color="tab:blue", linewidth=1.5, label="CoM reference")
        ax.plot(sim["t"], sim[f"com_{c}"], color="tab:cyan", linewidth=1.0, linestyle="--", label="CoM measured")
        lo = min(sim[f"left_sole_{c}"].min(), sim[f"right_sole_{c}"].min()) - 0.12
        hi = max(sim[f"left_sole_{c}"].max(), sim[f"right_sole_{c}"].max()) + 0.12
        ax.set_ylim(lo, hi)  # a touch-down's near-zero force can put a single tick's CoP far away
        ax.set_ylabel(f"{c} [m]")
        ax.grid(True, linewidth=0.3)
    xs.legend(loc="upper left", fontsize=8, ncol=4)

    shade(heights, sim, spans)
    heights.plot(sim["t"], sim["com_z"], color="tab:cyan", label="CoM height [m]")
    heights.plot(sim["t"], sim["com_ref_z"], color="tab:blue", linewidth=0.8, label="CoM height reference [m]")
    if "waist_drop" in sim:
        heights.plot(sim["t"], sim["waist_drop"], color="k", linewidth=1.0, label="waist drop (low-level) [m]")
    if "box_lift" in sim:
        heights.plot(sim["t"], sim["box_lift"].clip(lower=-0.1), color="tab:brown", linewidth=1.5,
                     label="box lift [m]")
    if "grip" in sim:
        heights.plot(sim["t"], 0.1 * sim["grip"], color="tab:pink", linewidth=1.0, label="grip x 0.1")
    heights.set_xlabel("t [s]")
    heights.grid(True, linewidth=0.3)
    heights.legend(loc="upper left", fontsize=8, ncol=3)

    for side, colour in (("left", "tab:green"), ("right", "tab:olive")):
        contact = sim[f"{side}_contact"] == 1
        top.scatter(sim.loc[contact, f"{side}_sole_x"], sim.loc[contact, f"{side}_sole_y"], s=2, color=colour,
                    label=f"{side} sole in contact")
    top.plot(sim["com_ref_x"], sim["com_ref_y"], color="tab:blue", linewidth=1.2, label="CoM reference")
    top.plot(sim["com_x"], sim["com_y"], color="tab:cyan", linewidth=0.8, linestyle="--", label="CoM measured")
    if "box_x" in sim:
        top.plot(sim["box_x"].iloc[0], sim["box_y"].iloc[0], "s", color="tab:brown", markersize=10, label="box")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.grid(True, linewidth=0.3)
    top.legend(loc="upper left", fontsize=8, ncol=3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    print(f"wrote {out}")
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("directory")
    p.add_argument("--out", default=None)
    a = p.parse_args()
    if not os.path.isfile(os.path.join(a.directory, "sim.csv")):
        print(f"plot_run: {a.directory}/sim.csv not found (run `locoman run CONFIG --out {a.directory}` first)",
              file=sys.stderr)
        return 2
    plot(a.directory, a.out or os.path.join(a.directory, "run.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
