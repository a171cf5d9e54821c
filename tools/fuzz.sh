#!/usr/bin/env bash
# Coverage-guided fuzzing of rivernav's readers of other people's files, with cargo-fuzz
# (libFuzzer) on the stable toolchain (tests/fuzz/README.md). Runs each named target (all
# six by default) for RUNS executions (default 1e6), each input limited to 1 s and the
# process to 512 MB, and prints a line of figures per target. New coverage goes to
# fuzz/corpus/<target>/, a crash to fuzz/artifacts/<target>/ (keep it, once fixed, in
# tests/fuzz/crashes/<target>/ so that the test build replays it).
#
#   cargo install cargo-fuzz && tools/fuzz.sh [TARGET ...]
#
# NO_BUILD=1 runs the targets as last built (for runs beside a change to the sources).
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${RUNS:-1000000}"
targets=("$@")
[ "${#targets[@]}" -gt 0 ] || targets=(map_spec mcap rrd weights chunk onnx)
command -v cargo-fuzz >/dev/null || { echo "tools/fuzz.sh: needs cargo-fuzz: cargo install cargo-fuzz" >&2; exit 1; }

# -s none: no sanitizer, so the stable toolchain builds it; -a: debug assertions (overflow
# checks) on, so that arithmetic on sizes read from a file fails loudly.
flags=(-s none -a)
[ "${NO_BUILD:-}" = 1 ] || cargo fuzz build "${flags[@]}"
bin="fuzz/target/$(rustc -vV | sed -n 's/^host: //p')/release"
mkdir -p fuzz/logs
for t in "${targets[@]}"; do
  mkdir -p "fuzz/corpus/$t" "fuzz/artifacts/$t"
  log="fuzz/logs/$t.log"
  start=$(date +%s)
  status=0
  "$bin/$t" "fuzz/corpus/$t" "tests/fuzz/corpus/$t" \
    -runs="$runs" -timeout=1 -rss_limit_mb=512 -malloc_limit_mb=512 -print_final_stats=1 \
    -artifact_prefix="fuzz/artifacts/$t/" >"$log" 2>&1 || status=$?
  secs=$(( $(date +%s) - start ))
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "$log" | tail -1)
  cov=$(grep -oE 'cov: [0-9]+' "$log" | tail -1 | cut -d' ' -f2)
  corpus=$(find "fuzz/corpus/$t" -type f | wc -l)
  if [ "$status" -eq 0 ]; then verdict="no crash, no hang, no memory overrun"; else verdict="FAILED (exit $status): see $log and fuzz/artifacts/$t/"; fi
  echo "$t: ${execs:-?} executions in ${secs} s, peak RSS ${rss:-?} MB, coverage ${cov:-?} edges, corpus $corpus inputs: $verdict"
done
