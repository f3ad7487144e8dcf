#!/usr/bin/env bash
# bench_security: what DDS Security costs the node graph (docs/security.md). Runs
# tests/bench/bench_graph.sh (lossless throughput and latency, realtime 30 Hz latency) with
# security off and then on, with the governance of each protection choice:
#   off            plain DDS
#   none/none      authentication and write access control only (no submessage protection)
#   none/sign      control topics signed, streams (frame, detections, observations) not
#   sign/sign      everything signed (the default of make_certs.sh)
#   encrypt/encrypt everything encrypted
# usage: tests/bench/bench_security.sh [BUILD_DIR] [CHOICE ...]   (default: all five)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$root/build}"
shift || true
choices=("$@")
[ ${#choices[@]} -gt 0 ] || choices=(off none/none none/sign sign/sign encrypt/encrypt)
work="$(mktemp -d /tmp/pom_bench_security.XXXXXX)"
trap 'rm -rf "$work"' EXIT
for c in "${choices[@]}"; do
  echo "== security $c"
  if [ "$c" = off ]; then
    POM_SECURITY=off "$root/tests/bench/bench_graph.sh" "$build"
    continue
  fi
  certs="$work/${c/\//_}"
  "$root/launch_scripts/make_certs.sh" "$certs" --streams "${c%/*}" --control "${c#*/}" >/dev/null
  POM_SECURITY=on POM_SECURITY_DIR="$certs" "$root/tests/bench/bench_graph.sh" "$build"
done
