# Sourced by the benchmark scripts that start node processes: `bench_begin NAME` makes a work
# folder (/tmp/pom_NAME.XXXXXX, in $work), points Cyclone at POM_BENCH_DDS or config/dds.xml,
# and at exit kills every process whose pid is in the `pids` array and removes the folder.
# Expects $root (the repository) to be set.
bench_cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
bench_begin() {
  work="$(mktemp -d "/tmp/pom_$1.XXXXXX")"
  pids=()
  trap bench_cleanup EXIT
  export CYCLONEDDS_URI="file://${POM_BENCH_DDS:-$root/config/dds.xml}"
}
