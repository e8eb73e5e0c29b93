#!/usr/bin/env bash
# The web console's browser tests (ctest label `browser`): node's test runner drives Debian's chromium-headless-shell
# through playwright-core (tools/web, installed by scripts/install_deps.sh). Exit 77 (ctest: skipped) with the reason
# when a piece is missing; no test downloads anything.
set -euo pipefail
src="$1"; locoman="$2"; artifacts="$3"
chromium="${CHROMIUM:-$(command -v chromium-headless-shell || true)}"
if [ -z "$chromium" ]; then
  echo "SKIP: chromium-headless-shell not found (apt-get install chromium-headless-shell, or set CHROMIUM)"; exit 77
fi
if ! command -v node >/dev/null 2>&1 || [ "$(node -p 'process.versions.node.split(".")[0]')" -lt 20 ]; then
  echo "SKIP: node >= 20 not found (playwright-core 1.66 needs it)"; exit 77
fi
if [ ! -f "$src/tools/web/node_modules/playwright-core/package.json" ]; then
  echo "SKIP: playwright-core not installed in tools/web (run scripts/install_deps.sh)"; exit 77
fi
mkdir -p "$artifacts"
export CHROMIUM="$chromium" LOCOMAN="$locoman" LOCOMAN_SOURCE_DIR="$src" ARTIFACT_DIR="$artifacts"
exec node --test --test-reporter=spec "$src/tests/web/console.test.mjs"
