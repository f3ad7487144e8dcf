#!/usr/bin/env bash
# bench_realtime: the node graph against the in-process pipeline, like for like, on the same
# decoded frames of one simulated scenario (pom_sim move_one_object, 532 frames 640x480,
# built-in features, oracle detections):
#  - in process: bench_inprocess, pom_offline's loop on frames decoded beforehand;
#  - the graph at 30 Hz in realtime mode (owner, detector, lifting, reid, relations as
#    processes on loopback; pom_replay decodes every frame before the first publication and
#    stamps each at publication): frames processed, stamp -> relations-ack p50 / p99;
#  - CPU per frame of each side, user + system of every process from /proc (the replay's
#    publishing phase only: its decoding is not a camera's work), and their ratio;
#  - the graph in lossless mode (paced on the acks, window 2): frames per second.
# usage: tests/bench/bench_realtime.sh [BUILD_DIR]
#   POM_BENCH_RUNS=3 (runs of each side; the median is printed), POM_BENCH_DATA=DIR (a
#   scenario folder made before; default: simulated here), POM_BENCH_SECURITY=off|on,
#   POM_BENCH_RATE=30, POM_BENCH_DDS=FILE (a Cyclone config instead of config/dds.xml),
#   POM_BENCH_LOSSLESS=0 (skip the lossless runs), POM_BENCH_DETECTIONS=node|frame: the oracle detections through pom_detector (default, as
#   config/graph.yaml runs it) or taken by pom_lifting from the frame itself (--detections
#   frame, no detector process: one reader of the whole frame less).
# DDS domains 203 and 204.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$root/build}"
runs="${POM_BENCH_RUNS:-3}"
security="${POM_BENCH_SECURITY:-off}"
rate="${POM_BENCH_RATE:-30}"
detections="${POM_BENCH_DETECTIONS:-node}"
# shellcheck source=bench_lib.sh
source "$root/tests/bench/bench_lib.sh"
bench_begin bench_realtime
n="$build/bin"
data="${POM_BENCH_DATA:-}"
if [ -z "$data" ]; then
  data="$work/data"
  "$n/pom_sim" --scenario move_one_object --out "$data" --quiet >/dev/null
fi
frames=$(grep -vc '^#' "$data/rgb.txt")

cpu_of() {  # PID...: user + system seconds of each process, from /proc/PID/stat
  local p
  for p in "$@"; do
    awk -v hz="$(getconf CLK_TCK)" '{sub(/.*\) /, ""); printf "%s ", ($12 + $13) / hz}' \
      "/proc/$p/stat"
  done
}

graph_run() {  # DOMAIN MODE OUT_JSON: one replay through a fresh graph
  local d=$1 mode=$2 out=$3 replay_args
  rm -f "$work/own.db"*
  pids=()
  names=()  # the node of each pid, for the per-node CPU
  local common=(--domain "$d" --security "$security")
  "$n/pom_memory_owner" --db "$work/own.db" "${common[@]}" 2>"$work/owner.log" & pids+=($!)
  names+=(owner)
  if [ "$detections" = node ]; then
    "$n/pom_detector" "${common[@]}" --mode "$mode" 2>"$work/detector.log" & pids+=($!)
    names+=(detector)
  fi
  "$n/pom_lifting" "${common[@]}" --mode "$mode" --detections "${detections/node/topic}" \
    2>"$work/lifting.log" & pids+=($!)
  "$n/pom_reid" "${common[@]}" --mode "$mode" 2>"$work/reid.log" & pids+=($!)
  "$n/pom_relations" "${common[@]}" --mode "$mode" 2>"$work/relations.log" & pids+=($!)
  names+=(lifting reid relations)
  if [ "$mode" = realtime ]; then
    replay_args=(--rate "$rate" --restamp --mode realtime --pace-on relations)
  else
    replay_args=(--lossless --window 2 --pace-on relations)
  fi
  [ "$detections" = node ] || replay_args+=(--readers 2)
  "$n/pom_replay" --dataset "$data" "${common[@]}" "${replay_args[@]}" \
    --report "$work/replay.json" >/dev/null 2>"$work/replay.log" &
  local replay=$!
  # The nodes' CPU from the first publication (the replay says so after decoding).
  until grep -q "publishing" "$work/replay.log" 2>/dev/null; do
    kill -0 "$replay" 2>/dev/null || { cat "$work/replay.log" >&2; return 1; }
    sleep 0.05
  done
  local before after
  before=$(cpu_of "${pids[@]}")
  wait "$replay" || true
  after=$(cpu_of "${pids[@]}")
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait "${pids[@]}" 2>/dev/null || true
  pids=()
  python3 - "$work/replay.json" "$before" "$after" "$out" "${names[*]}" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
names = sys.argv[5].split()
d = [float(a) - float(b) for a, b in zip(sys.argv[3].split(), sys.argv[2].split())]
r["node_cpu_s"] = dict(zip(names, d))
nodes = sum(d)
r["nodes_cpu_s"] = nodes
r["graph_cpu_s"] = nodes + r["cpu_s"]
r["cpu_ms_per_frame"] = 1000 * r["graph_cpu_s"] / max(1, r["acked"])
json.dump(r, open(sys.argv[4], "w"))
PY
}

echo "bench_realtime: $frames frames of $data, $runs runs, DDS Security $security," \
  "detections from the $detections," \
  "$(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
for i in $(seq "$runs"); do
  "$n/../tests/bench/bench_inprocess" --dataset "$data" --out "$work/inproc" >"$work/inproc$i.json"
  graph_run 203 realtime "$work/rt$i.json"
  if [ "${POM_BENCH_LOSSLESS:-1}" = 1 ]; then graph_run 204 lossless "$work/ll$i.json"; fi
  echo "run $i (load $(cut -d' ' -f1 /proc/loadavg)): in-process $(cat "$work/inproc$i.json")"
  echo "  realtime $(cat "$work/rt$i.json")"
  if [ -f "$work/ll$i.json" ]; then echo "  lossless $(cat "$work/ll$i.json")"; fi
done
python3 - "$work" "$runs" "$frames" "$rate" <<'PY'
import json, os, statistics as st, sys
w, runs, frames, rate = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
load = lambda k, i: json.load(open(f"{w}/{k}{i}.json"))
ip = [load("inproc", i) for i in range(1, runs + 1)]
rt = [load("rt", i) for i in range(1, runs + 1)]
ll = [load("ll", i) for i in range(1, runs + 1) if os.path.exists(f"{w}/ll{i}.json")]
med = lambda xs: st.median(xs)
ip_cpu = med([r["cpu_ms_per_frame"] for r in ip])
rt_cpu = med([r["cpu_ms_per_frame"] for r in rt])
print(f"median of {runs} runs, {frames} frames:")
print(f"  in process: {ip_cpu:.2f} ms CPU per frame, {med([r['frames'] / r['wall_s'] for r in ip]):.0f} frames/s")
print(f"  graph at {rate} Hz, realtime: processed {med([100 * r['acked'] / max(1, r['published']) for r in rt]):.1f} % "
      f"of {med([r['published'] for r in rt]):.0f} published; stamp -> relations ack "
      f"p50 {med([r['latency_p50_ms'] for r in rt]):.1f} ms, p99 {med([r['latency_p99_ms'] for r in rt]):.1f} ms; "
      f"{rt_cpu:.2f} ms CPU per frame (replay {med([1000 * r['cpu_s'] / max(1, r['acked']) for r in rt]):.2f})")
print(f"  CPU per frame, graph / in process: {rt_cpu / ip_cpu:.2f}")
if ll:
    print(f"  graph, lossless: {med([r['fps'] for r in ll]):.1f} frames/s, "
          f"{med([r['cpu_ms_per_frame'] for r in ll]):.2f} ms CPU per frame, "
          f"p50 {med([r['latency_p50_ms'] for r in ll]):.1f} ms, p99 {med([r['latency_p99_ms'] for r in ll]):.1f} ms")
else:
    print("  graph, lossless: not run (POM_BENCH_LOSSLESS=0)")
PY
