#!/usr/bin/env bash
# package_consumer_test: installs the build into a temporary prefix, builds the consumer in
# tests/package against it with find_package(pom), runs it (one frame through the engine), and
# checks that an installed node finds its installed config (no source path compiled in).
# usage: consumer_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build="$1"
src="$2"
work="$(mktemp -d /tmp/pom_package.XXXXXX)"
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
generator=()
if command -v ninja >/dev/null 2>&1; then generator=(-G Ninja); fi
cmake -S "$src/tests/package" -B "$work/build" "${generator[@]}" \
  -DCMAKE_PREFIX_PATH="$work/prefix" >"$work/configure.log" 2>&1 || { cat "$work/configure.log"; exit 1; }
cmake --build "$work/build" >"$work/build.log" 2>&1 || { cat "$work/build.log"; exit 1; }
"$work/build/consumer"
test -f "$work/prefix/share/pom/config/dds.xml"
test -f "$work/prefix/share/pom/idl/pom.idl"
# The installed owner runs with the installed dds.xml (CYCLONEDDS_URI unset).
env -u CYCLONEDDS_URI "$work/prefix/bin/pom_memory_owner" --help >/dev/null
echo "package consumer: ok"
