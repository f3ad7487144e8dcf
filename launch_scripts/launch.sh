#!/usr/bin/env bash
# Starts a node graph from a launch description and supervises it (tools/launch/main.cpp):
#   launch_scripts/launch.sh CONFIG [--domain N] [--run-dir DIR] [--set NAME=VALUE]...
#   launch_scripts/launch.sh --status [RUN_DIR]
# e.g. launch_scripts/launch.sh config/graph.yaml --domain 7. It stays in the foreground,
# prints a status table on every change (also in RUN_DIR/status), restarts the nodes that crash
# when the description says restart: true, and stops them all on Ctrl-C or
# launch_scripts/stop.sh [RUN_DIR]. Logs: RUN_DIR/logs/<node>.log. RUN_DIR defaults to the
# description's run_dir (/tmp/pom-run for config/graph.yaml), or $POM_RUN_DIR when set.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${POM_BUILD_DIR:-$root/build}"
if [[ "${1:-}" == "--status" ]]; then
  run="${2:-${POM_RUN_DIR:-/tmp/pom-run}}"
  if [[ ! -f "$run/status" ]]; then echo "launch.sh: no status in $run" >&2; exit 1; fi
  cat "$run/status"
  exit 0
fi
if [[ $# -lt 1 ]]; then
  sed -n '2,9p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2
  exit 2
fi
launcher="$build/bin/pom_launch"
if [[ ! -x "$launcher" ]]; then
  echo "launch.sh: $launcher is not built: launch_scripts/build.sh pom_launch pom_memory_owner" \
       "pom_detector pom_lifting pom_reid pom_relations pom_replay" >&2
  exit 1
fi
args=("$@")
if [[ -n "${POM_RUN_DIR:-}" ]] && [[ " $* " != *" --run-dir "* ]]; then
  args+=(--run-dir "$POM_RUN_DIR")
fi
exec "$launcher" --bin-dir "$build/bin" "${args[@]}"
