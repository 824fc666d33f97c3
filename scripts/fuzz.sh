#!/usr/bin/env bash
# Fuzzes fmloc's parsers with libFuzzer (fuzz/, docs/security.md), one target after another.
#   scripts/fuzz.sh [-t SECONDS] [TARGET...]
# Builds build-fuzz (clang, AddressSanitizer + UndefinedBehaviorSanitizer), then runs each TARGET
# (all of them when none is named) for SECONDS (default 60), starting from its committed seeds
# fuzz/corpus/TARGET and what earlier runs kept in build-fuzz/corpus/TARGET. Prints one line per
# target: executions, seconds, corpus size, and the input that failed, if any. Exits 1 when a target
# failed; build-fuzz/fuzz_TARGET FILE reproduces it, build-fuzz/logs/TARGET.log holds the report.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=60
if [ "${1:-}" = -t ]; then
  seconds=$2
  shift 2
fi
all=(image_decode safetensors model_config tokenizer tables local_features llm_answers hub_names map_store landmark_file image_view align_pairs printable results_formats torch_checkpoint ini serve_request map_connections transition_graph global_index)
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=("${all[@]}")
for t in "${targets[@]}"; do
  [[ " ${all[*]} " == *" $t "* ]] || { echo "fuzz.sh: no target '$t' (known: ${all[*]})" >&2; exit 2; }
done

bash scripts/install-deps.sh --fuzz
[ -f build-fuzz/CMakeCache.txt ] || cmake -S fuzz -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14
cmake --build build-fuzz -- "${targets[@]/#/fuzz_}"

failed=0
for t in "${targets[@]}"; do
  mkdir -p "build-fuzz/corpus/$t" build-fuzz/crashes build-fuzz/logs
  log="build-fuzz/logs/$t.log"
  # -timeout: one input taking 10 s is a hang; -rss_limit_mb: memory past 2 GiB is a finding too.
  status=0
  "build-fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="build-fuzz/crashes/$t-" "build-fuzz/corpus/$t" "fuzz/corpus/$t" >"$log" 2>&1 || status=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  time=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log" | tail -1)
  corpus=$(find "build-fuzz/corpus/$t" -type f | wc -l)
  if [ $status -eq 0 ]; then
    printf '%-16s %12s executions in %4s s, corpus %5d\n' "$t" "${runs:-?}" "${time:-$seconds}" "$corpus"
  else
    failed=1
    unit=$(sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$log" | tail -1)
    printf '%-16s %12s executions, FAILED (exit %d): %s, report in %s\n' "$t" "${runs:-?}" "$status" \
      "${unit:-no input saved}" "$log"
  fi
done
exit $failed
