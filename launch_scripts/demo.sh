#!/usr/bin/env bash
# The main command: installs what is missing, builds, renders a simulated apartment scenario
# (the camera wearer picks a mug from the counter, carries it and places it on a desk), launches
# the node graph (memory owner, detector, lifting, reid, relations, vlm_state as separate
# processes over DDS on loopback), replays the scenario losslessly through it, prints the memory
# and its evaluation against the simulator's ground truth, and stops everything.
# Before stopping the graph it asks the tool server (pom_tool_server, Appendix F tools) a few
# questions through pom_agent's one-tool client and prints the answers.
#   POM_DEMO_SCENARIO=fridge_open_take_close ./launch_scripts/demo.sh   (another scenario)
#   ./launch_scripts/demo.sh --view   (also the browser view, pom_view: prints its address,
#                                      keeps the graph and the view up until Ctrl-C;
#                                      POM_VIEW_PORT sets its port, 8780 by default)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
view=false
for arg in "$@"; do
  case "$arg" in
    --view) view=true ;;
    *) echo "demo: unknown argument '$arg' (the only one is --view)" >&2; exit 2 ;;
  esac
done
"$root/launch_scripts/setup.sh"
targets=(pom_sim pom_record pom_replay pom_launch pom_eval pom_memory_owner pom_detector
  pom_lifting pom_reid pom_relations pom_vlm_state pom_tool_server pom_agent)
if $view; then targets+=(pom_view); fi
"$root/launch_scripts/build.sh" "${targets[@]}" >/dev/null
build="${POM_BUILD_DIR:-$root/build}"
out="${POM_DEMO_OUT:-$root/out/demo}"
scenario="${POM_DEMO_SCENARIO:-move_one_object}"
domain="${POM_DEMO_DOMAIN:-17}"
export CYCLONEDDS_URI="file://$root/config/dds.xml"
rm -rf "$out"
mkdir -p "$out"

echo "== 1. simulating '$scenario'"
"$build/bin/pom_sim" --scenario "$scenario" --out "$out/dataset" --quiet
"$build/bin/pom_record" --import "$out/dataset" --out "$out/scenario.lcm" >/dev/null

echo "== 2. launching the node graph on DDS domain $domain (logs in $out/run/logs)"
"$root/launch_scripts/launch.sh" "$root/config/graph.yaml" --domain "$domain" \
  --run-dir "$out/run" --set db="$out/memory.db" --set tool_port=0 --set view="$view" \
  --set view_port="${POM_VIEW_PORT:-8780}" >"$out/launch.log" 2>&1 &
launcher=$!
trap '"$root/launch_scripts/stop.sh" "$out/run" >/dev/null 2>&1 || kill $launcher 2>/dev/null || true' EXIT
view_url=""
if $view; then
  for _ in $(seq 100); do
    view_port="$(cat "$out/run/view.port" 2>/dev/null || true)"
    [ -n "$view_port" ] && break
    sleep 0.1
  done
  if [ -n "$view_port" ]; then
    view_url="http://127.0.0.1:$view_port/"
    echo "   the view: open $view_url in a browser (it shows the memory live)"
  else
    echo "demo: the view did not start (see $out/run/logs/view.log)" >&2
  fi
fi

echo "== 3. replaying the recording losslessly (each frame paced on its acks)"
"$build/bin/pom_replay" "$out/scenario.lcm" --lossless --domain "$domain" \
  --timeout 60
sleep 1  # the last narration's STATE update

echo "== 4. asking the tool server (the Appendix F tools over HTTP)"
port=""
for _ in $(seq 100); do
  port="$(cat "$out/run/tool_server.port" 2>/dev/null || true)"
  [ -n "$port" ] && break
  sleep 0.1
done
ask() {  # ask TOOL ARGS_JSON: prints the text an LLM agent would read
  echo "-- $1 $2"
  "$build/bin/pom_agent" tool "$1" "$2" --tools "http://127.0.0.1:$port" | sed 's/^/   /' || true
}
if [ -n "$port" ]; then
  ask retrieve_objects_by_appearance '{"text": "mug on the desk", "k": 3}'
  ask query_db '{"sql": "SELECT category, count(*) FROM Objects GROUP BY category ORDER BY 2 DESC LIMIT 5"}'
  ask temporal_loc '{"text": "mug"}'
  ask spatial_loc '{"text": "kitchen"}'
  ask list_objects '{"state": "in hand"}'
else
  echo "demo: the tool server did not start (see $out/run/logs/tool_server.log)" >&2
fi
if ! $view; then
  "$root/launch_scripts/stop.sh" "$out/run" >/dev/null
  wait $launcher 2>/dev/null || true
  trap - EXIT
fi

echo "== 5. the memory ($out/memory.db)"
sqlite3 -column -header "$out/memory.db" "
  SELECT o.object_id AS id, o.category, d.state,
         printf('%6.2f %6.2f %6.2f', (d.min_x + d.max_x) / 2, (d.min_y + d.max_y) / 2,
                (d.min_z + d.max_z) / 2) AS centre_m,
         CASE d.dynamic WHEN 1 THEN 'dynamic' ELSE '' END AS flag,
         (SELECT group_concat(r.relation || ' ' || r.other_id, ', ') FROM object_relations r
           WHERE r.object_id = o.object_id) AS related
    FROM Objects o JOIN object_details d USING (object_id) ORDER BY o.object_id;"

echo "== 6. evaluation against the ground truth"
"$build/bin/pom_eval" --ground-truth "$out/dataset/ground_truth.json" \
  --memory "$out/memory.db" --json "$out/scores.json"
echo "demo: outputs in $out (memory.db, scores.json, scenario.lcm, dataset/)"
if $view; then
  echo "== 7. the graph and the view stay up: $view_url (Ctrl-C stops them)"
  trap ':' INT  # Ctrl-C reaches the launcher too (it stops the graph); this script goes on
  wait $launcher 2>/dev/null || true
  "$root/launch_scripts/stop.sh" "$out/run" >/dev/null 2>&1 || true
  trap - EXIT INT
  echo "demo: the graph and the view are stopped"
fi
