#!/usr/bin/env bash
# Runs pom_sim + pom_offline + pom_eval on every named scenario, clean (--noise none) and noisy
# (--noise realistic), on SEEDS seeds each (seed k = the scenario's seed + k, as pom_sim_eval),
# with the default engine config, and prints a Markdown table of mean / worst seed per metric
# (worst = lowest, or highest for fragmentation, id switches, duplicates, false_dynamic and the
# centre error). It goes through the files and the command-line tools, as a user would;
# build/bin/pom_sim_eval computes the same scores in one process, faster.
# usage: tests/bench/eval_scenarios.sh [BUILD_DIR] [OUT_DIR] [SEEDS=10]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$root/build}"
out="${2:-/tmp/pom_eval_scenarios}"
seeds="${3:-10}"
mkdir -p "$out"
keys=(precision recall receptacle_recall centre_error_m purity fragmentation id_switches duplicates
      dynamic_reid_rate false_dynamic relation_precision relation_recall state_accuracy
      state_accuracy_over_time where_is_success)
printf '| scenario | noise | %s |\n' "$(IFS='|'; echo "${keys[*]}" | sed 's/|/ | /g')"
printf '|---|---|%s\n' "$(for k in "${keys[@]}"; do printf -- '---|'; done)"
"$build/bin/pom_sim" --list | while read -r scenario _ first _; do
  for noise in none realistic; do
    files=()
    for ((k = 0; k < seeds; ++k)); do
      seed=$((first + k))
      d="$out/$scenario-$noise-$seed"
      "$build/bin/pom_sim" --scenario "$scenario" --seed "$seed" --noise "$noise" \
        --out "$d/data" --quiet >/dev/null
      "$build/bin/pom_offline" --dataset "$d/data" --out "$d/out" --overwrite --quiet >/dev/null 2>&1 || true
      "$build/bin/pom_eval" --ground-truth "$d/data/ground_truth.json" \
        --memory "$d/out/memory.db" --json "$d/scores.json" --quiet >/dev/null
      files+=("$d/scores.json")
    done
    row=$(python3 - "${#keys[@]}" "${keys[@]}" "${files[@]}" <<'PY'
import json, sys
n = int(sys.argv[1]); keys = sys.argv[2:2 + n]; runs = [json.load(open(f)) for f in sys.argv[2 + n:]]
higher_is_worse = {"centre_error_m", "fragmentation", "id_switches", "duplicates", "false_dynamic"}
cells = []
for k in keys:
    v = [r.get(k) for r in runs if isinstance(r.get(k), (int, float))]
    if not v:
        cells.append("n/a")
        continue
    worst = max(v) if k in higher_is_worse else min(v)
    cells.append(f"{sum(v) / len(v):.3f} / {worst:.3f}")
print(" | ".join(cells))
PY
)
    printf '| %s | %s | %s |\n' "$scenario" "$noise" "$row"
  done
done
