#!/usr/bin/env bash
# Stops a node graph started by launch.sh:  launch_scripts/stop.sh [RUN_DIR]
# (RUN_DIR: the launcher's run dir, default $POM_RUN_DIR or /tmp/pom-run). Sends SIGTERM to the
# launcher, which stops its nodes (SIGTERM, then SIGKILL after the description's
# stop_timeout_s); nodes left behind by a launcher that was itself killed are stopped from their
# pid files. Only processes whose command line is a POM executable are signalled.
set -uo pipefail
run="${1:-${POM_RUN_DIR:-/tmp/pom-run}}"
if [[ ! -d "$run" ]]; then echo "stop.sh: no run dir $run" >&2; exit 1; fi

is_pom() {  # pid name: the process runs a POM executable
  local cmd
  [[ "$1" =~ ^[0-9]+$ && -r "/proc/$1/cmdline" ]] || return 1
  cmd="$(tr '\0' ' ' < "/proc/$1/cmdline" 2>/dev/null)" || return 1
  [[ "$cmd" == *"$2"* ]]
}

wait_gone() {  # pid seconds
  local i
  for ((i = 0; i < $2 * 10; i++)); do
    kill -0 "$1" 2>/dev/null || return 0
    sleep 0.1
  done
  return 1
}

stopped=0
if [[ -f "$run/launch.pid" ]]; then
  pid="$(cat "$run/launch.pid")"
  if is_pom "$pid" pom_launch; then
    kill -TERM "$pid"
    if wait_gone "$pid" 30; then
      echo "stop.sh: launcher $pid stopped"
    else
      echo "stop.sh: launcher $pid still running after 30 s: SIGKILL" >&2
      kill -KILL "$pid" 2>/dev/null
    fi
    stopped=1
  fi
  rm -f "$run/launch.pid"
fi
for f in "$run"/pids/*.pid; do
  [[ -f "$f" ]] || continue
  pid="$(cat "$f")"
  if is_pom "$pid" pom_; then
    echo "stop.sh: stopping leftover node $(basename "$f" .pid) (pid $pid)"
    kill -TERM "$pid" 2>/dev/null
    wait_gone "$pid" 5 || kill -KILL "$pid" 2>/dev/null
    stopped=1
  fi
  rm -f "$f"
done
[[ $stopped == 1 ]] || echo "stop.sh: nothing running in $run"
exit 0
