#!/usr/bin/env bash
# bench_graph: the node graph end to end over DDS (owner, detector, lifting, reid, relations
# as separate processes, loopback), 640x480 demo scene, built-in features:
#  - lossless: every frame, paced on acks (window 2), acked frames per second and latency
#    from publication to the relations ack;
#  - realtime: frames published at 30 Hz with wall-clock stamps, nodes in realtime mode (latest
#    frame wins); acked frames per second, latency from frame stamp to the reid ack, drops;
#  - pom_offline on the same data, for the ratio.
# usage: tests/bench/bench_graph.sh [BUILD_DIR]   (prints one JSON object per run; DDS domains
# 201 and 202, apart from the tests')
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$root/build}"
work="$(mktemp -d /tmp/pom_bench_graph.XXXXXX)"
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
export CYCLONEDDS_URI="file://$root/config/dds.xml"
n="$build/bin"
"$n/pom_demo_scene" --out "$work/data" >/dev/null
frames=$(grep -vc '^#' "$work/data/rgb.txt")

offline=$("$n/pom_offline" --dataset "$work/data" --out "$work/offline" --quiet 2>/dev/null | head -1)
echo "offline: $offline"

graph() {  # domain mode
  local d=$1 mode=$2
  rm -f "$work/own$d.db"*
  "$n/pom_memory_owner" --db "$work/own$d.db" --domain "$d" 2>"$work/own$d.log" &
  "$n/pom_detector" --domain "$d" --mode "$mode" 2>/dev/null &
  "$n/pom_lifting" --domain "$d" --mode "$mode" 2>/dev/null &
  "$n/pom_reid" --domain "$d" --mode "$mode" 2>/dev/null &
  "$n/pom_relations" --domain "$d" 2>/dev/null &
}

graph 201 lossless
"$n/pom_replay" --dataset "$work/data" --domain 201 --window 2 --report "$work/lossless.json" >/dev/null
echo "lossless ($frames frames): $(cat "$work/lossless.json")"
kill $(jobs -p); wait 2>/dev/null || true

graph 202 realtime
"$n/pom_replay" --dataset "$work/data" --domain 202 --rate 30 --restamp --pace-on reid \
  --report "$work/realtime.json" >/dev/null
echo "realtime 30 Hz ($frames frames): $(cat "$work/realtime.json")"
