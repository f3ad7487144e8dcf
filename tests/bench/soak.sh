#!/usr/bin/env bash
# soak: a recording looped through the node graph in realtime mode (owner, detector, lifting,
# reid, relations on loopback, every node --mode realtime, DDS Security off), every node's RSS
# (/proc/PID/status), processing latency p99 and inputs queued (its Health heartbeat, through
# pom_monitor), and the replay's publication -> relations-ack p99, sampled every 10 s into
# a table. At the end it checks, after the warm-up:
#  - RSS: no node grows by more than 5 % from the first samples after the warm-up to the last
#    ones (medians of three: one frame in flight moves a single sample by a few per cent);
#  - latency drift: the median of the replay's 10 s p99 in the last third is at most
#    POM_SOAK_DRIFT_FACTOR (2) times that of the first third plus POM_SOAK_DRIFT_MS (20 ms);
#    the ctest version, which runs beside the other tests on two cores and has only three
#    windows per third, allows 4 times plus 100 ms: it is there to catch leaks and stalls;
#  - the graph kept processing (frames acked in every window of the last third).
# Exit 0 when all hold, 1 otherwise (naming what failed), 2 on a setup error.
# usage: tests/bench/soak.sh MINUTES [BUILD_DIR]
#   POM_SOAK_DOMAIN (default 205), POM_SOAK_WARMUP_S (default 300, the test uses 30),
#   POM_SOAK_SAMPLE_S (default 10), POM_SOAK_DATA (a scenario folder; default the demo scene,
#   74 frames at 15 Hz), POM_SOAK_RATE (recorded pace scaled by it; default 2: 30 frames/s),
#   POM_SOAK_OUT (keep the samples table there).
set -euo pipefail
minutes="${1:?usage: soak.sh MINUTES [BUILD_DIR]}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${2:-$root/build}"
domain="${POM_SOAK_DOMAIN:-205}"
warmup="${POM_SOAK_WARMUP_S:-300}"
every="${POM_SOAK_SAMPLE_S:-10}"
rate="${POM_SOAK_RATE:-2}"
# shellcheck source=bench_lib.sh
source "$root/tests/bench/bench_lib.sh"
bench_begin soak
n="$build/bin"
data="${POM_SOAK_DATA:-}"
if [ -z "$data" ]; then
  data="$work/data"
  "$n/pom_demo_scene" --out "$data" >/dev/null
fi
"$n/pom_record" --import "$data" --out "$work/loop.lcm" >/dev/null 2>"$work/import.log" || {
  cat "$work/import.log" >&2
  exit 2
}
common=(--domain "$domain" --security off)
names=(owner detector lifting reid relations)
health_names=(memory_owner detector lifting reid relations)  # as they name themselves in Health
"$n/pom_memory_owner" --db "$work/own.db" "${common[@]}" 2>"$work/owner.log" & pids+=($!)
for node in detector lifting reid relations; do
  "$n/pom_$node" "${common[@]}" --mode realtime 2>"$work/$node.log" & pids+=($!)
done
nodes=("${pids[@]}")
"$n/pom_monitor" "${common[@]}" >"$work/monitor.log" 2>/dev/null & pids+=($!)
"$n/pom_replay" "$work/loop.lcm" "${common[@]}" --mode realtime --rate "$rate" --loop \
  --pace-on relations --stats-every "$every" >"$work/replay.log" 2>"$work/replay.err" &
replay=$!
pids+=($replay)
end=$(($(date +%s) + minutes * 60))
start=$(date +%s)
table="$work/samples.tsv"
echo -e "t_s\tnode\trss_kb\tp99_ms\tqueued\tprocessed\tdropped" >"$table"
echo "soak: $minutes min, warm-up $warmup s, sample every $every s, domain $domain," \
  "$(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
while [ "$(date +%s)" -lt "$end" ]; do
  sleep "$every"
  kill -0 "$replay" 2>/dev/null || { echo "soak: the replay ended early" >&2; cat "$work/replay.err" >&2; exit 1; }
  t=$(($(date +%s) - start))
  for i in "${!names[@]}"; do
    pid=${nodes[$i]}
    kill -0 "$pid" 2>/dev/null || { echo "soak: ${names[$i]} died" >&2; tail -5 "$work/${names[$i]}.log" >&2; exit 1; }
    rss=$(awk '/^VmRSS/ {print $2}' "/proc/$pid/status")
    h=$(grep "^${health_names[$i]} " "$work/monitor.log" | tail -1 || true)
    p99=$(sed -n 's/.* p99 *\([0-9.]*\) .*/\1/p' <<<"$h")
    queued=$(sed -n 's/.*queued \([0-9]*\) .*/\1/p' <<<"$h")
    processed=$(sed -n 's/.*processed \([0-9]*\) .*/\1/p' <<<"$h")
    dropped=$(sed -n 's/.*dropped \([0-9]*\) .*/\1/p' <<<"$h")
    echo -e "$t\t${names[$i]}\t$rss\t${p99:-nan}\t${queued:-nan}\t${processed:-nan}\t${dropped:-nan}" >>"$table"
  done
  w=$(grep "stats:" "$work/replay.log" | tail -1 | sed "s/^replay: stats: //" || true)
  echo -e "$t\treplay\t-\t$(sed -n 's/.*p99 \([0-9.]*\) ms.*/\1/p' <<<"$w")\t-\t$(sed -n 's/.*, \([0-9]*\) acked.*/\1/p' <<<"$w")\t-" >>"$table"
  echo "soak: ${t} s: replay $w"
done
[ -n "${POM_SOAK_OUT:-}" ] && cp "$table" "$POM_SOAK_OUT"
python3 - "$table" "$warmup" <<'PY'
import csv, os, statistics as st, sys
rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
warmup = float(sys.argv[2])
after = [r for r in rows if float(r["t_s"]) >= warmup]
failed = []
print("node        RSS after warm-up -> at the end (growth)   p99 ms first -> last   queued max")
for node in ["owner", "detector", "lifting", "reid", "relations"]:
    rs = [r for r in after if r["node"] == node]
    if len(rs) < 2:
        failed.append(f"{node}: fewer than 2 samples after the warm-up")
        continue
    # Medians of the first and the last three samples: a frame or two in flight (1.5 MB
    # each) moves a single sample by a few per cent either way; a leak moves the medians.
    k = min(3, len(rs) // 2)
    a = st.median(float(r["rss_kb"]) for r in rs[:k])
    b = st.median(float(r["rss_kb"]) for r in rs[-k:])
    growth = 100 * (b - a) / a
    q = max(float(r["queued"]) for r in rs if r["queued"] != "nan") if any(r["queued"] != "nan" for r in rs) else float("nan")
    print(f"{node:<11} {a / 1024:8.1f} MiB -> {b / 1024:8.1f} MiB ({growth:+.2f} %)   "
          f"{rs[0]['p99_ms']:>6} -> {rs[-1]['p99_ms']:>6}   {q:.0f}")
    if growth > 5:
        failed.append(f"{node}: RSS grew {growth:.1f} % after the warm-up ({a:.0f} -> {b:.0f} kB)")
rp = [r for r in after if r["node"] == "replay" and r["p99_ms"] not in ("", "nan")]
if len(rp) >= 3:
    k = max(1, len(rp) // 3)
    first = st.median(float(r["p99_ms"]) for r in rp[:k])
    last = st.median(float(r["p99_ms"]) for r in rp[-k:])
    print(f"replay p99 (publication -> relations ack, per {len(rp)} windows): median of the first third {first:.1f} ms, of the last third {last:.1f} ms")
    factor = float(os.environ.get("POM_SOAK_DRIFT_FACTOR", "2"))
    margin = float(os.environ.get("POM_SOAK_DRIFT_MS", "20"))
    if last > factor * first + margin:
        failed.append(f"latency drift: p99 {first:.1f} ms -> {last:.1f} ms")
    if any(r["processed"] in ("", "0") for r in rp[-k:]):
        failed.append("the graph stopped acknowledging frames in the last third")
else:
    failed.append("fewer than 3 latency windows after the warm-up")
for f in failed:
    print("FAIL:", f)
sys.exit(1 if failed else 0)
PY
