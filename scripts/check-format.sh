#!/usr/bin/env bash
# Fails when a tracked C or C++ file is not as clang-format (with .clang-format) writes it.
# The style is pinned to clang-format 14, Debian 12's: other versions break lines
# differently, so with another one the check says so and is skipped. To fix the files:
#   git ls-files '*.cpp' '*.hpp' '*.h' '*.c' | xargs clang-format -i
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh >/dev/null
version=$(clang-format --version | sed -n 's/.*version \([0-9]*\)\..*/\1/p')
if [ "$version" != 14 ]; then
  echo "check-format: clang-format $version, but the style is pinned to 14: skipped"
  exit 0
fi
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h' '*.c')
if ! clang-format --dry-run --Werror "${files[@]}" 2>/tmp/check-format.$$; then
  # one line per file, at its first difference
  grep -o '^[^:]*:[0-9]*:[0-9]*: error' /tmp/check-format.$$ | sed 's/: error$//' | sort -s -t: -k1,1 -u |
    sed 's/^/check-format: not clang-formatted from /' >&2
  rm -f /tmp/check-format.$$
  echo "check-format: fix with: git ls-files '*.cpp' '*.hpp' '*.h' '*.c' | xargs clang-format -i" >&2
  exit 1
fi
rm -f /tmp/check-format.$$
echo "check-format: ${#files[@]} files clang-formatted"
