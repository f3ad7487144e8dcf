#!/usr/bin/env bash
# Builds every test and executable with ASan + UBSan (tests/configure_sanitized.sh) and runs the
# whole ctest suite on it, unit and multi-process integration tests alike: a leak, an invalid
# access or undefined behaviour in a test or in any node it starts fails the test.
#   tests/run_sanitized.sh [BUILD_DIR] [CTEST_ARGS...]     (default build-sanitize; CI)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build-sanitize}"
shift || true
"$root/tests/configure_sanitized.sh" "$build"
cmake --build "$build" --parallel "${POM_JOBS:-$(nproc)}"
# Leaks are reported when a process exits normally (nodes stop on SIGTERM); a report, a bad
# access or undefined behaviour exits non-zero, which the tests see.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=23:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
cd "$build"
# package_consumer_test builds an outside project with the plain compiler against this build's
# installed libraries: it cannot link against sanitizer-instrumented ones.
ctest --output-on-failure --timeout 900 -j "${POM_TEST_JOBS:-$(nproc)}" -E '^package_consumer_test$' "$@"
