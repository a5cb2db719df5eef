#!/usr/bin/env bash
# Fails when a tracked C or C++ file is not as clang-format (with .clang-format) writes it.
# The style is pinned to clang-format 14, Debian 12's: other versions break lines
# differently. With another version the check is skipped, unless --strict (what .ci/run
# passes) makes that a failure. To fix the files:
#   git ls-files -z '*.cpp' '*.hpp' '*.h' '*.c' | xargs -0 clang-format-14 -i
set -euo pipefail
cd "$(dirname "$0")/.."
strict=0
[ "${1:-}" = --strict ] && strict=1
command -v clang-format-14 >/dev/null || command -v clang-format >/dev/null || bash scripts/install-deps.sh >/dev/null
tool=$(command -v clang-format-14 || command -v clang-format)
version=$("$tool" --version | sed -n 's/.*version \([0-9][0-9]*\)\..*/\1/p')
if [ "$version" != 14 ]; then
  echo "check-format: $tool is version '${version:-unknown}', but the style is pinned to 14" >&2
  [ "$strict" = 1 ] && exit 1
  echo "check-format: skipped" >&2
  exit 0
fi
mapfile -d '' files < <(git ls-files -z '*.cpp' '*.hpp' '*.h' '*.c')
if [ ${#files[@]} -eq 0 ]; then
  echo "check-format: git ls-files found no C or C++ file (not a git checkout?)" >&2
  exit 1
fi
for f in "${files[@]}"; do
  [ -r "$f" ] || { echo "check-format: $f: tracked, but not readable in the working tree" >&2; exit 1; }
done
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! "$tool" --dry-run --Werror "${files[@]}" 2>"$log"; then
  # one line per file, at its first difference; anything else clang-format said, as it said it
  found=$(grep -o '^[^:]*:[0-9]*:[0-9]*: error: code should be clang-formatted' "$log" |
    sed 's/: error: .*//' | sort -s -t: -k1,1 -u || true)
  if [ -n "$found" ]; then
    sed 's/^/check-format: not clang-formatted from /' <<<"$found" >&2
    echo "check-format: fix with: git ls-files -z '*.cpp' '*.hpp' '*.h' '*.c' | xargs -0 $tool -i" >&2
  else
    sed 's/^/check-format: clang-format: /' "$log" >&2
  fi
  exit 1
fi
echo "check-format: ${#files[@]} files clang-formatted ($tool)"
