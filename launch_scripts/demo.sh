#!/usr/bin/env bash
# The main command: installs what is missing, builds, renders the built-in demo scene (two
# tables, small objects, a mug carried from one table to the other while the camera looks
# away), runs the memory pipeline over it and prints the memory.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/launch_scripts/setup.sh"
"$root/launch_scripts/build.sh" pom_demo_scene pom_offline
build="${POM_BUILD_DIR:-$root/build}"
out="${POM_DEMO_OUT:-$root/out/demo}"
rm -rf "$out/dataset"
"$build/nodes/sim/pom_demo_scene" --out "$out/dataset"
"$build/nodes/offline/pom_offline" --dataset "$out/dataset" --config "$root/config/memory.yaml" \
  --out "$out" --print
echo "demo: the mug keeps its id after the move; ground truth in $out/dataset/ground_truth.txt"
