#!/usr/bin/env bash
# Installs the Debian packages convmotion builds and tests with; skips what is present.
# Used by the README's commands and by .ci/run. Needs root (or sudo) for apt-get.
set -euo pipefail

packages=(
  cmake ninja-build g++ pkg-config       # build
  libeigen3-dev libopenblas-dev          # math
  nlohmann-json3-dev libcli11-dev        # JSON header parsing, command line
  libgtest-dev                           # tests
  zlib1g-dev                             # gzip pose files (Human3.6M)
  libcairo2-dev fonts-dejavu-core        # motionpred render's PNG and GIF frames, text in DejaVu Sans
  libgif-dev                             # motionpred render's GIF animations
  libexpat1-dev                          # the render tests parse the SVG
  libbenchmark-dev                       # bench/ (compiled in CI, not timed)
  time                                   # /usr/bin/time -v: peak RSS in tools/compare.py
  clang libclang-rt-dev                  # fuzzers and sanitizers
  clang-format git                       # scripts/check-format.sh
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
