#!/usr/bin/env bash
# Fails, naming each file, when clang-format 14 (Debian 12's, with the repository's .clang-format)
# would change any C++ file of the source tree. Exits 77 (skipped) without clang-format 14:
# another version formats some constructs differently.
# Usage: check_format.sh SOURCE_DIR
set -euo pipefail
root=$1
fmt=$(command -v clang-format-14 || true)
if [ -z "$fmt" ]; then
  echo "clang-format-14 is not installed: skipped (apt-get install clang-format)"
  exit 77
fi
cd "$root"
mapfile -t files < <(find apps bench calibration capture console core deform export fuzz pipeline \
  render studio texture tests tracking -name node_modules -prune -o \
  \( -name '*.cc' -o -name '*.h' \) -print | sort)
mapfile -t bad < <("$fmt" --dry-run --style=file "${files[@]}" 2>&1 |
  sed -n 's/^\([^:]*\):[0-9]*:[0-9]*: warning: code should be clang-formatted.*/\1/p' | sort -u)
if [ "${#bad[@]}" -gt 0 ]; then
  echo "${#bad[@]} of ${#files[@]} files differ from clang-format (fix: $fmt -i FILE):"
  printf '  %s\n' "${bad[@]}"
  exit 1
fi
echo "${#files[@]} files match clang-format"
