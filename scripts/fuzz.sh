#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ (clang, ASan + UBSan with float-cast-overflow) in
# build-fuzz/ and runs each one for SECONDS_PER_TARGET seconds (default 60), $(nproc) targets
# at a time, after replaying fuzz/regressions/<target>/. Exits non-zero on any finding: the
# input is kept in build-fuzz/findings/, the log in build-fuzz/logs/.
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]   (build dir: $LWIT_FUZZ_BUILD_DIR or build-fuzz)
# Fixtures: build/fixtures when scripts/test.sh made it, else only what the targets need is
# generated into build-fuzz/fixtures. Corpora grow in build-fuzz/corpus/ from run to run.
# Installs clang and libFuzzer first when they are missing (scripts/setup.sh --fuzz).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --fuzz
seconds=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_model_file fuzz_json fuzz_npy fuzz_image fuzz_episode
                                      fuzz_tokenizer fuzz_begin_episode fuzz_step_detections)
build=$(realpath -m "${LWIT_FUZZ_BUILD_DIR:-build-fuzz}")
py=/usr/bin/python3

fixtures=$PWD/build/fixtures
if [ ! -f "$fixtures/weights/small.lwt" ] || [ ! -f "$fixtures/policy/policy.lwt" ]; then
  fixtures=$build/fixtures
  [ -f "$fixtures/weights/small.lwt" ] ||
    LWIT_FIXTURES_DIR=$fixtures PYTHONPATH=converters $py tests/weights/make_weight_fixtures.py
  [ -f "$fixtures/policy/policy.lwt" ] ||
    PYTHONPATH=converters $py -m lwit.fixtures_policy "$fixtures/policy"
fi

CC=clang CXX=clang++ cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only -DNDEBUG" -DLWIT_BUILD_FUZZ=ON -DLWIT_BUILD_IO=ON \
  -DLWIT_BUILD_TESTS=OFF -DLWIT_BUILD_BENCH=OFF -DLWIT_BUILD_EXAMPLES=OFF \
  -DLWIT_FUZZ_FIXTURES_DIR="$fixtures" >/dev/null
cmake --build "$build" -j "$(nproc)" --target "${targets[@]}"
$py fuzz/make_seeds.py "$fixtures" "$build/seeds"

export LWIT_FIXTURES_DIR=$fixtures
export ASAN_OPTIONS=abort_on_error=1:detect_leaks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
mkdir -p "$build/logs" "$build/findings"
# One target: its regressions replayed, then fuzzed; prints one result line (then, on a
# finding, the report's first lines) and returns non-zero on any failure.
fuzz_target() {
  local t=$1 log=$build/logs/$1.log runs cov
  local regressions=(fuzz/regressions/"$t"/*)
  if [ -e "${regressions[0]}" ] && ! "$build/bin/$t" -timeout=120 "${regressions[@]}" >"$log.regressions" 2>&1; then
    echo "$t: a regression input fails (fuzz/regressions/$t/, log $log.regressions)"
    return 1
  fi
  mkdir -p "$build/corpus/$t"
  # The first input also pays the set-up (binding the policy); a policy step takes seconds
  # under the sanitizers and coverage instrumentation, so only a hang of minutes is a finding.
  if "$build/bin/$t" -max_total_time="$seconds" -timeout=600 -rss_limit_mb=2560 -print_final_stats=1 \
       -artifact_prefix="$build/findings/$t-" "$build/corpus/$t" "$build/seeds/$t" >"$log" 2>&1; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    cov=$(grep -E '^#[0-9]+.*(DONE|cov:)' "$log" | tail -1 | grep -oE 'cov: [0-9]+ ft: [0-9]+')
    echo "$t: ok, $runs executions in ${seconds} s, $cov"
  else
    echo "$t: FINDING (log $log, input in $build/findings/)"
    grep -E 'ERROR|runtime error|oracle|SUMMARY' "$log" | head -3 | sed 's/^/  /'
    return 1
  fi
}

# A fuzzer is one process on one core: the targets run $(nproc) at a time, each for its full
# SECONDS_PER_TARGET on a core of its own, and their results print in the targets' order.
lanes=$(nproc)
for t in "${targets[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$lanes" ]; do wait -n || true; done
  if fuzz_target "$t" >"$build/logs/$t.result"; then echo 0; else echo 1; fi >"$build/logs/$t.status" &
done
wait
failed=()
for t in "${targets[@]}"; do
  cat "$build/logs/$t.result"
  [ "$(cat "$build/logs/$t.status")" = 0 ] || failed+=("$t")
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: findings in ${failed[*]}"
  exit 1
fi
echo "fuzz: no findings (${#targets[@]} targets, ${seconds} s each)"
