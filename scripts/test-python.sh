#!/usr/bin/env bash
# The Python module from this checkout, as a user gets it: `pip wheel .` in a fresh virtual
# environment, the wheel installed (with Ray and pytest) into a second one, and
# python/tests run against that install from outside the checkout. Also checks that the
# extension needs no shared library beyond the C/C++ runtime and zlib, so the wheel runs on
# a machine without the build dependencies (OpenBLAS, Eigen, ...).
# Usage: scripts/test-python.sh [motionpred]   (motionpred: for the bit-exactness tests;
# default build-ci/motionpred, then build/motionpred)
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
mp=${1:-}
if [ -z "$mp" ]; then
  for c in build-ci/motionpred build/motionpred; do [ -x "$c" ] && { mp=$repo/$c; break; }; done
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 -m venv "$work/build-env"
echo "test-python: pip wheel . (builds the extension)"
"$work/build-env/bin/pip" wheel -q --no-deps . -w "$work/dist"
wheel=$(ls "$work"/dist/convmotion-*.whl)
echo "test-python: built $(basename "$wheel")"
python3 -m venv "$work/env"
"$work/env/bin/pip" install -q "$wheel" "ray[data]==2.60.0" "pytest==9.2.0"
ext=$(ls "$work"/env/lib/python3*/site-packages/convmotion/_convmotion*.so)
# What the dynamic linker must find for the extension: the C/C++ runtime and zlib only.
extra=$(ldd "$ext" | awk '{print $1}' | grep -v -E '^(linux-vdso\.so|/lib64/ld-linux-x86-64\.so|lib(c|m|stdc\+\+|gcc_s|z|pthread|dl)\.so)' || true)
if [ -n "$extra" ]; then
  echo "test-python: $ext needs libraries a user may not have: $extra" >&2
  exit 1
fi
echo "test-python: the extension links only the C/C++ runtime and zlib"
cd "$work"  # import the installed package, not python/ of the checkout
CONVMOTION_MOTIONPRED=$mp "$work/env/bin/python" -m pytest -q -p no:cacheprovider "$repo/python/tests"
