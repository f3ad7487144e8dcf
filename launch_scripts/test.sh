#!/usr/bin/env bash
# The test command: installs what is missing, configures, builds and runs every test (ctest).
# Tests that need ../shared/data skip with a message when it is absent.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/launch_scripts/setup.sh"
"$root/launch_scripts/build.sh"
cd "${POM_BUILD_DIR:-$root/build}"
ctest --output-on-failure --timeout 900 -j "${POM_TEST_JOBS:-$(nproc)}" "$@"
