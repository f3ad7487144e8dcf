#!/usr/bin/env bash
# Runs pom_sim + pom_offline + pom_eval on every named scenario, clean (--noise none) and noisy
# (--noise realistic), with the default engine config, and prints a Markdown table.
# usage: tests/bench/eval_scenarios.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$root/build}"
out="${2:-/tmp/pom_eval_scenarios}"
mkdir -p "$out"
keys=(precision recall centre_error_m purity fragmentation id_switches duplicates dynamic_reid_rate false_dynamic relation_precision relation_recall state_accuracy where_is_success)
printf '| scenario | noise | %s |\n' "$(IFS='|'; echo "${keys[*]}" | sed 's/|/ | /g')"
printf '|---|---|%s\n' "$(for k in "${keys[@]}"; do printf -- '---|'; done)"
for scenario in $("$build/bin/pom_sim" --list | awk '{print $1}'); do
  for noise in none realistic; do
    d="$out/$scenario-$noise"
    "$build/bin/pom_sim" --scenario "$scenario" --noise "$noise" --out "$d/data" --quiet >/dev/null
    "$build/bin/pom_offline" --dataset "$d/data" --out "$d/out" --quiet >/dev/null 2>&1 || true
    "$build/bin/pom_eval" --ground-truth "$d/data/ground_truth.json" --memory "$d/out/memory.db" \
      --json "$d/scores.json" --quiet >/dev/null
    row=$(python3 - "$d/scores.json" "${keys[@]}" <<'PY' 2>/dev/null || jq -r '.' "$d/scores.json"
import json, sys
s = json.load(open(sys.argv[1]))
def f(v):
    if v is None: return "n/a"
    if isinstance(v, float): return f"{v:.3f}"
    return str(v)
print(" | ".join(f(s.get(k)) for k in sys.argv[2:]))
PY
)
    printf '| %s | %s | %s |\n' "$scenario" "$noise" "$row"
  done
done
