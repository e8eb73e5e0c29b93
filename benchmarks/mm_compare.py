#!/usr/bin/env python3
"""Same-run comparison of locoman's `ipm` with PIQP on a Maros-Meszaros folder.

PIQP is a measuring instrument kept outside this repository: its headers and the script compare_mm.sh that builds a
PIQP driver (g++ -O3 -march=native) and alternates the two solvers problem by problem in one run (the "anchor"). This
script runs that comparison several times, since the speed of a shared host changes from minute to minute, and reports
each run's solved counts, ratio of shifted geometric means (shift 10 ms, problems both solve) and worst problem, and
the median ratio over the runs.

Usage: mm_compare.py --locoman EXE --anchor DIR [--folder DIR] [--eps 1e-6] [--runs 5]
Exit status: 0 done, 1 a run failed, 2 bad input (no anchor, no folder).
"""
import argparse
import os
import re
import statistics
import subprocess
import sys

SUMMARY = re.compile(r"solved: ipm (\d+), PIQP (\d+) of (\d+); shifted geometric mean over both-solved: "
                     r"ipm ([\d.]+) ms, PIQP ([\d.]+) ms, ratio ([\d.]+)")
WORST = re.compile(r"^\s+(\S+)\s+ipm (True|False)\s+([\d.]+) ms\s+(\S+) it \| PIQP (True|False)\s+([\d.]+) ms\s+(\S+) it")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--locoman", required=True, help="the locoman executable")
    ap.add_argument("--anchor", default="", help="folder holding compare_mm.sh and PIQP's headers")
    ap.add_argument("--folder", required=True, help="Maros-Meszaros folder (SIF/QPS files and the reference CSV)")
    ap.add_argument("--eps", default="1e-6")
    ap.add_argument("--runs", type=int, default=5)
    a = ap.parse_args()
    script = os.path.join(a.anchor, "compare_mm.sh")
    if not a.anchor or not os.path.isfile(script):
        print(f"mm_compare: no anchor: expected compare_mm.sh in '{a.anchor}' (configure with "
              f"-DLOCOMAN_PIQP_ANCHOR=<folder>)", file=sys.stderr)
        return 2
    if not os.path.isdir(a.folder):
        print(f"mm_compare: '{a.folder}' is not a folder of Maros-Meszaros problems", file=sys.stderr)
        return 2
    ratios = []
    for run in range(a.runs):
        p = subprocess.run(["bash", script, a.locoman, a.folder, a.eps], capture_output=True, text=True)
        m = SUMMARY.search(p.stdout)
        if p.returncode != 0 or not m:
            print(f"mm_compare: run {run + 1} failed (exit {p.returncode}):\n{p.stdout}{p.stderr}", file=sys.stderr)
            return 1
        worst = ""
        for line in p.stdout.splitlines():
            w = WORST.match(line)
            if w and w.group(2) == "True" and w.group(5) == "True":
                worst = f"{w.group(1)} {float(w.group(3)):.2f} ms / {float(w.group(6)):.2f} ms"
                break
        ratio = float(m.group(6))
        ratios.append(ratio)
        print(f"run {run + 1}: solved ipm {m.group(1)}, PIQP {m.group(2)} of {m.group(3)}; shifted geometric mean "
              f"ipm {m.group(4)} ms, PIQP {m.group(5)} ms, ratio {ratio:.3f}; worst both-solved {worst}", flush=True)
    print(f"eps={a.eps} runs={len(ratios)} median_ratio={statistics.median(ratios):.3f} "
          f"min={min(ratios):.3f} max={max(ratios):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
