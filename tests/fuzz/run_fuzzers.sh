#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan, the whole tree instrumented:
# tests/configure_sanitized.sh, the build tests/run_sanitized.sh uses too) and runs each
# for SECONDS (default 60) from the seeds pom_fuzz_seeds writes plus what earlier runs found.
#   tests/fuzz/run_fuzzers.sh [SECONDS] [BUILD_DIR]      (CI: 10 s each)
# A crash, a sanitizer report or an exception other than the target's own error type stops the
# run; the input is left as BUILD_DIR/fuzz-artifacts/<target>-crash-* and the script fails.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
seconds="${1:-60}"
build="${2:-$root/build-fuzz}"
"$root/tests/configure_sanitized.sh" "$build"
targets=(fuzz_config fuzz_dataset fuzz_recording fuzz_idl)
cmake --build "$build" --parallel "${POM_JOBS:-$(nproc)}" --target "${targets[@]}" pom_fuzz_seeds
fuzz="$build/tests/fuzz"
work="$build/fuzz-work"
mkdir -p "$work" "$build/fuzz-artifacts"
# One DDS domain of its own for the targets that join one (fuzz_idl, the seed writer).
export POM_FUZZ_DOMAIN="${POM_FUZZ_DOMAIN:-229}"
"$fuzz/pom_fuzz_seeds" "$work/seeds" >/dev/null
declare -A seeds=([fuzz_config]="$root/config" [fuzz_dataset]="$work/seeds/dataset"
                  [fuzz_recording]="$work/seeds/recording" [fuzz_idl]="$work/seeds/idl")
status=0
for t in "${targets[@]}"; do
  corpus="$work/corpus/$t"
  mkdir -p "$corpus"
  log="$work/$t.log"
  # -rss_limit_mb: an input that makes a reader allocate without bound is a finding too.
  if ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 \
     UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     "$fuzz/$t" -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=65536 -timeout=10 \
       -artifact_prefix="$build/fuzz-artifacts/$t-" "$corpus" "${seeds[$t]}" >"$log" 2>&1; then
    echo "fuzz: $t: $(grep -Eo '#[0-9]+ +DONE.*' "$log" | tail -n 1 || tail -n 1 "$log")"
  else
    echo "fuzz: $t FAILED (log $log):" >&2
    grep -E "ERROR|SUMMARY|terminate|what\(\)|Test unit written" "$log" | head -n 20 >&2 || tail -n 30 "$log" >&2
    status=1
  fi
done
exit "$status"
