#!/usr/bin/env bash
# Installs every build, test and notebook dependency of locoman from Debian 12 packages.
# Idempotent: packages already present are skipped; `apt-get update` runs at most once per call.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config git
  libeigen3-dev
  libsuitesparse-dev
  coinor-libipopt-dev
  libnlopt-dev libnlopt-cxx-dev
  libceres-dev
  libdart-dev libdart-utils-urdf-dev libdart-external-ikfast-dev
  liburdfdom-dev
  libyaml-cpp-dev
  libssl-dev
  libcli11-dev
  libspdlog-dev libfmt-dev
  libsdl2-dev
  libgtest-dev libgmock-dev googletest
  libbenchmark-dev
  python3 python3-yaml python3-numpy python3-matplotlib python3-pandas
  clang-14 libclang-rt-14-dev
  jupyter-nbconvert python3-ipykernel python3-nbformat
  slurm-wlm munge   # locoman sweep --backend slurm and its test (a single-node Slurm started by the test)
  libboost-dev nlohmann-json3-dev chromium-headless-shell   # the web console (Beast, JSON) and its browser tests
)

# The console's browser tests drive chromium through playwright-core, pinned in tools/web/package-lock.json and
# installed there with `npm ci` (never at test time; it downloads no browser). Node >= 20 is needed; Debian 12's
# nodejs is 18, so an existing node (e.g. NodeSource's) is kept, and without node >= 20 the browser tests skip.
install_web_test_tools() {
  local dir
  dir="$(cd "$(dirname "$0")/.." && pwd)/tools/web"
  if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    echo "install_deps: no node/npm: the console's browser tests will be skipped"
    return 0
  fi
  if [ -f "$dir/node_modules/playwright-core/package.json" ] &&
     grep -q '"version": "1.66.0"' "$dir/node_modules/playwright-core/package.json"; then
    return 0
  fi
  echo "install_deps: npm ci in tools/web (playwright-core 1.66.0, three 0.187.0)"
  (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
}

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#PACKAGES[@]} packages already installed"
  install_web_test_tools
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install_deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
install_web_test_tools
echo "install_deps: done"
