#!/usr/bin/env bash
# The test command: installs what is missing, configures, builds and runs every test (ctest).
# Tests that need the real TUM fixtures (CMake variable POM_SHARED_DATA_DIR) skip with a
# message when they are absent.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/launch_scripts/setup.sh"
"$root/launch_scripts/build.sh"
cd "${POM_BUILD_DIR:-$root/build}"
ctest --output-on-failure --timeout 900 -j "${POM_TEST_JOBS:-$(nproc)}" "$@"
