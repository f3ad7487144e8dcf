#!/usr/bin/env bash
# Configures and builds POM into ./build (Ninja, ccache when present). Extra arguments are
# build targets (default: everything). POM_BUILD_DIR, POM_JOBS and POM_WERROR=ON|OFF adjust it.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${POM_BUILD_DIR:-$root/build}"
generator=()
if command -v ninja >/dev/null 2>&1; then generator=(-G Ninja); fi
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
fi
# POM_WERROR=ON|OFF (CI sets ON) switches warnings-as-errors on an existing build too.
if [ -n "${POM_WERROR:-}" ]; then
  cmake -S "$root" -B "$build" -DPOM_WERROR="$POM_WERROR" >/dev/null
fi
jobs="${POM_JOBS:-$(nproc)}"
if [ $# -gt 0 ]; then
  cmake --build "$build" --parallel "$jobs" --target "$@"
else
  cmake --build "$build" --parallel "$jobs"
fi
