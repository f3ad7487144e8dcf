# The lossless node graph (docs/architecture.md, The node graph): memory owner, oracle detector,
# lifting, reid and relations as separate processes on one DDS domain. Start it with
#   launch_scripts/launch.sh config/graph.yaml [--domain N] [--run-dir DIR]
# then feed it: pom_replay --dataset DIR --lossless, or pom_replay RECORDING.lcm --lossless
# (pom_replay authenticates as "replay"; with --set security=off give it --security off too).
# Stop with Ctrl-C or launch_scripts/stop.sh [DIR]. Keys: tools/launch/launch_file.hpp.
run_dir: /tmp/pom-run            # launch.pid, pids/, logs/<node>.log, status, memory.db
domain: 0
vars:
  db: ${run_dir}/memory.db       # --set db=/path/memory.db to keep another one
  tool_port: "8765"              # --set tool_port=0: any free port (see ${run_dir}/tool_server.port)
  view: "false"                  # --set view=true: also the browser view (pom_view)
  view_port: "8780"              # its port on 127.0.0.1 (0: any free port, see ${run_dir}/view.port)
  # DDS Security (docs/security.md): each node authenticates with its own certificate (its name,
  # from $POM_SECURITY_DIR or ~/.config/pom/security, made by launch_scripts/make_certs.sh) and
  # publishes only the topics its permissions grant. --set security=off: plain DDS, where any
  # process on the domain can write the memory.
  security: "on"
common_args: [--domain, "${domain}", --security, "${security}"]
restart_delay_s: 0.2             # a crashed node is back after this (plus its start-up)
max_restarts: 5                  # within restart_window_s; then the node is given up
restart_window_s: 30
stop_timeout_s: 5
nodes:
  # The owner first: it reloads the database and republishes the memory (transient-local).
  - name: memory_owner
    executable: pom_memory_owner
    args: [--db, "${db}"]
    restart: true
    start_delay_s: 0.2
  - name: detector
    executable: pom_detector
    restart: true
  - name: lifting
    executable: pom_lifting
    restart: true
  # reid rebuilds its view from pom/object after a restart; the owner applies a resent update
  # once (duplicate update ids), so a lossless replay survives a crash of it.
  - name: reid
    executable: pom_reid
    restart: true
  - name: relations
    executable: pom_relations
    restart: true
  # STATE and the action buffer from pom/narration (built-in rules; config/vlm_state.yaml for
  # an LLM / VLM).
  - name: vlm_state
    executable: pom_vlm_state
    restart: true
  # The perception tools (docs/tools.md): reads the memory from the bus and the store
  # read-only; never writes it.
  - name: tool_server
    executable: pom_tool_server
    args: [--config, "${config_dir}/tool_server.yaml", --store, "${db}", --port, "${tool_port}",
           --port-file, "${run_dir}/tool_server.port"]
    restart: true
  # The browser view (optional: --set view=true; the demo's --view): reads the memory from the
  # bus, the store once read-only for the history; never writes either. http://127.0.0.1:8780/
  - name: view
    executable: pom_view
    enabled: "${view}"
    args: [--store, "${db}", --port, "${view_port}", --port-file, "${run_dir}/view.port"]
    restart: true
