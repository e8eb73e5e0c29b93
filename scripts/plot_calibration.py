#!/usr/bin/env python3
"""Plot a `locoman calibrate` report folder: the residual of each chain over the recording (top) and the ratio
estimates with their error bars (2 sigma: analytic and block bootstrap) beside the static length ratios (bottom);
ratios the calibration did not identify are drawn hollow and named. Usage: plot_calibration.py DIR [--out FILE.png].
Needs matplotlib and pandas."""
import argparse
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

CHAINS = ["head", "left_arm", "right_arm", "left_leg", "right_leg", "pelvis_height"]


def plot(directory, out):
    res = pd.read_csv(os.path.join(directory, "residuals.csv"))
    ratios = pd.read_csv(os.path.join(directory, "ratios.csv"))
    missing = [c for c in CHAINS if c not in res.columns]
    if missing or "t" not in res.columns:
        raise ValueError(f"{directory}/residuals.csv: expected columns t,{','.join(CHAINS)}; missing {missing}")
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 8), gridspec_kw={"height_ratios": [3, 2]})
    # Break the lines where frames are missing (dropouts, frozen or non-rigid samples).
    dt = res["t"].diff().median()
    gaps = res.index[res["t"].diff() > 3.0 * dt]
    for g in gaps:
        res.loc[g - 0.5] = [res.loc[g, "t"] - dt] + [float("nan")] * (len(res.columns) - 1)
    res = res.sort_index().reset_index(drop=True)
    for c in CHAINS:
        top.plot(res["t"], 100.0 * res[c], linewidth=0.9, label=c.replace("_", " "))
    top.set_xlabel("t [s]")
    top.set_ylabel("|residual| [cm]")
    top.set_title("Cartesian target minus the FK of the joint targets (calibrated ratio), per chain")
    top.grid(alpha=0.3)
    top.legend(ncol=3, fontsize=8)

    x = range(len(ratios))
    for i, row in ratios.iterrows():
        ok = int(row["identified"]) == 1
        colour = "tab:blue" if ok else "tab:red"
        sb = row["sigma_bootstrap"]
        bottom.errorbar(i - 0.1, row["value"], yerr=2.0 * row["sigma"], fmt="o", color=colour,
                        mfc=colour if ok else "none", capsize=4, label="estimate, 2 sigma" if i == 0 else None)
        if not (isinstance(sb, float) and math.isnan(sb)):
            bottom.errorbar(i + 0.1, row["value"], yerr=2.0 * sb, fmt="s", color="tab:orange",
                            mfc="tab:orange" if ok else "none", capsize=4,
                            label="2 sigma (block bootstrap)" if i == 0 else None)
        bottom.plot([i - 0.3, i + 0.3], [row["static"], row["static"]], color="0.4", linestyle="--",
                    label="static length ratio" if i == 0 else None)
        if not ok:
            bottom.annotate("not identified", (i, row["value"]), textcoords="offset points", xytext=(0, 12),
                            ha="center", fontsize=7, color="tab:red")
    bottom.set_xticks(list(x))
    bottom.set_xticklabels([c.replace("_", " ") for c in ratios["chain"]])
    bottom.set_ylabel("robot / human ratio")
    bottom.grid(alpha=0.3)
    bottom.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


def main(argv):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("directory")
    p.add_argument("--out", default=None)
    a = p.parse_args(argv)
    out = a.out or os.path.join(a.directory, "calibration.png")
    try:
        plot(a.directory, out)
    except (OSError, ValueError, KeyError) as e:
        print(f"plot_calibration.py: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
