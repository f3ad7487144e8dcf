#!/usr/bin/env bash
# bench_scale: the graph with a large memory. For each size (default 10,000 and 100,000
# objects), a synthetic memory (bench_tools' apartment: furniture, small objects, built-in
# features, relations) is written to a store and served by pom_memory_owner; then
#  - a late joiner (bench_late_joiner) joins and reads pom/object until it holds every object:
#    seconds from joining (3 joiners one after the other, the median);
#  - the realtime graph (detector, lifting, reid, relations) joins that owner and gets 300
#    frames of pom_sim move_one_object at 30 Hz: the owner's per-update latency (apply, SQLite
#    commit, publication, ack; its Health p99) and reid's (its Health p99), and the replay's
#    stamp -> relations-ack p50 / p99.
# usage: tests/bench/bench_scale.sh [BUILD_DIR]   POM_SCALE_SIZES="10000 100000",
#   POM_BENCH_DATA=DIR (a scenario folder made before). DDS domains 206 and 207, security off.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$root/build}"
sizes="${POM_SCALE_SIZES:-10000 100000}"
# shellcheck source=bench_lib.sh
source "$root/tests/bench/bench_lib.sh"
bench_begin bench_scale
n="$build/bin"
b="$build/tests/bench"
data="${POM_BENCH_DATA:-}"
if [ -z "$data" ]; then
  data="$work/data"
  "$n/pom_sim" --scenario move_one_object --out "$data" --quiet >/dev/null
fi
echo "bench_scale: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
d=206
for size in $sizes; do
  db="$work/mem$size.db"
  t0=$(date +%s.%N)
  "$b/bench_tools" --objects "$size" --frames 1000 --calls 1 --only list_objects \
    --keep-db "$db" >/dev/null
  common=(--domain "$d" --security off)
  t1=$(date +%s.%N)
  "$n/pom_memory_owner" --db "$db" "${common[@]}" 2>"$work/owner$size.log" & owner=$!
  pids=($owner)
  until grep -q "serving" "$work/owner$size.log"; do sleep 0.05; done
  t2=$(date +%s.%N)
  joins=()
  for k in 1 2 3; do
    joins+=("$("$b/bench_late_joiner" --domain "$d" --objects "$size" --timeout 60 2>/dev/null)")
  done
  for node in detector lifting reid relations; do
    "$n/pom_$node" "${common[@]}" --mode realtime 2>"$work/$node$size.log" & pids+=($!)
  done
  "$n/pom_monitor" "${common[@]}" >"$work/monitor$size.log" 2>/dev/null & pids+=($!)
  "$n/pom_replay" --dataset "$data" "${common[@]}" --rate 30 --restamp --mode realtime \
    --pace-on relations --max-frames 300 --timeout 60 --report "$work/replay$size.json" \
    >/dev/null 2>"$work/replay$size.log" || true
  sleep 1.5  # the last heartbeats
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait "${pids[@]}" 2>/dev/null || true
  pids=()
  python3 - "$size" "$t0" "$t1" "$t2" "$work/replay$size.json" "$work/monitor$size.log" \
    "$work/reid$size.log" "${joins[@]}" <<'PY'
import json, re, statistics as st, sys
size, t0, t1, t2, report, monitor, reid_log = sys.argv[1:8]
joins = [json.loads(j) for j in sys.argv[8:]]
r = json.load(open(report)) if open(report).read().strip() else {}
last = {}
for line in open(monitor):
    m = re.match(r"(\S+)\s+pid.*processed (\d+).*dropped (\d+).*p50\s+([\d.]+) p90\s+([\d.]+) p99\s+([\d.]+)", line)
    if m:
        last[m.group(1)] = m.groups()[1:]
runs = ", ".join("%.2f" % j["all_s"] for j in joins)
view = re.findall(r"view holds (\d+) objects", open(reid_log).read())
print(f"{int(size):,} objects: store written in {float(t1) - float(t0):.1f} s, owner serving after {float(t2) - float(t1):.1f} s;"
      f" late joiner holds all {int(size):,} after {st.median(j['all_s'] for j in joins):.2f} s "
      f"(runs: {runs}; held {min(j['objects'] for j in joins)})")
o, q = last.get("memory_owner"), last.get("reid")
print(f"  realtime 30 Hz, {r.get('published', 0)} frames: acked {r.get('acked', 0)}, stamp -> relations ack "
      f"p50 {r.get('latency_p50_ms', 0):.1f} ms, p99 {r.get('latency_p99_ms', 0):.1f} ms; reid's view at start {view[0] if view else '?'} objects")
if o: print(f"  owner per update: p50 {o[2]} ms, p99 {o[4]} ms ({o[0]} updates)")
if q: print(f"  reid per frame: p50 {q[2]} ms, p99 {q[4]} ms ({q[0]} processed, {q[1]} dropped)")
PY
  d=$((d + 1))
done
