#!/usr/bin/env bash
# Configures BUILD_DIR (once) as the sanitizer build that CI and tests/fuzz/run_fuzzers.sh share:
# clang, AddressSanitizer + UndefinedBehaviorSanitizer (no recovery), -O1 -g, every target
# instrumented for libFuzzer's coverage too (-fsanitize=fuzzer-no-link), the fuzz targets on,
# benchmarks off. Needs `launch_scripts/setup.sh --fuzz` (clang, libclang-rt-dev).
#   tests/configure_sanitized.sh BUILD_DIR
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:?usage: tests/configure_sanitized.sh BUILD_DIR}"
[ -f "$build/CMakeCache.txt" ] && exit 0
generator=()
if command -v ninja >/dev/null 2>&1; then generator=(-G Ninja); fi
flags="-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer"
CC=clang CXX=clang++ cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_C_FLAGS_DEBUG="-g -O1" -DCMAKE_CXX_FLAGS_DEBUG="-g -O1" \
  -DPOM_BUILD_FUZZERS=ON -DPOM_BUILD_BENCHMARKS=OFF \
  -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags -fno-sanitize-recover=undefined" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
