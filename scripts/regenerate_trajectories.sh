#!/usr/bin/env bash
# Regenerates every committed pre-optimised trajectory: `locoman optimise` on each motion specification of
# problems/<robot>/motions/ into trajectories/<robot>/<motion>/ (trajectory.csv, meta.yaml, check.txt,
# trajectory.png). Exits non-zero when a motion does not converge or fails the independent checker.
# Usage: scripts/regenerate_trajectories.sh [ROBOT (default icub)]   (LOCOMAN: the binary, default a release build)
set -euo pipefail
cd "$(dirname "$0")/.."
robot="${1:-icub}"
locoman="${LOCOMAN:-build/release/src/apps/locoman}"
if [ ! -x "$locoman" ]; then
  echo "regenerate_trajectories: $locoman not found (build it: cmake --preset release && cmake --build --preset release)" >&2
  exit 2
fi
status=0
for spec in problems/"$robot"/motions/*.yaml; do
  name="$(basename "$spec" .yaml)"
  out="trajectories/$robot/$name"
  echo "== $name"
  if ! "$locoman" optimise "$spec" --out "$out"; then
    echo "regenerate_trajectories: $name FAILED (see $out/check.txt and $out/meta.yaml)" >&2
    status=1
  fi
done
exit $status
