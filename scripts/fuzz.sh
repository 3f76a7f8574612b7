#!/usr/bin/env bash
# Runs every libFuzzer target (docs/FUZZING.md) for SECONDS each (default 60), one after the
# other on one core, or PARALLEL at a time. The smoke run of the CI is `scripts/fuzz.sh`; the long run is
# `scripts/fuzz.sh 3600` (or more).
#
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]     (TARGET: scene, mesh_files, csv; default all)
# Environment:
#   BUILD_DIR  a build directory configured with -DBLOBTREE_FUZZ=ON (used as it is, after
#              building the fuzz targets); default: build-fuzz in the source tree, configured
#              with clang, -DBLOBTREE_SANITIZE=ON -DBLOBTREE_FUZZ=ON, RelWithDebInfo.
#   WORK_DIR   where the working corpora and crash files go (default: $BUILD_DIR/fuzz-work).
#              Each target's working corpus starts as a copy of fuzz/corpus/<target>/ and
#              fuzz/regressions/<target>/; new inputs are written there, never into the
#              repository.
#   RSS_LIMIT_MB (default 2048), TIMEOUT (seconds per input, default 10), JOBS (build, 2),
#   PARALLEL   how many targets run at the same time (default 1; each is one process).
#   SEED       libFuzzer's random seed (default: libFuzzer draws one). With a seed, a run
#              tries the same inputs in the same order, as many as the time allows.
# Exit status: 0 if no target found anything, 1 if one did (the crash files are printed),
# 2 for a usage or build error.
set -u -o pipefail

seconds=${1:-60}
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
    echo "usage: $0 [SECONDS] [TARGET...]" >&2
    exit 2
fi
shift $(($# > 0 ? 1 : 0))
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(scene mesh_files csv)

source_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=${BUILD_DIR:-$source_dir/build-fuzz}
jobs=${JOBS:-2}
rss_limit=${RSS_LIMIT_MB:-2048}
timeout=${TIMEOUT:-10}
parallel=${PARALLEL:-1}
seed_option=()
if [ -n "${SEED:-}" ]; then
    if ! [[ "$SEED" =~ ^[0-9]+$ ]]; then
        echo "fuzz.sh: SEED must be a non-negative integer, not '$SEED'" >&2
        exit 2
    fi
    seed_option=(-seed="$SEED")
fi
if ! [[ "$parallel" =~ ^[0-9]+$ ]] || [ "$parallel" -lt 1 ]; then
    echo "fuzz.sh: PARALLEL must be a positive integer, not '$parallel'" >&2
    exit 2
fi

if [ -z "${BUILD_DIR:-}" ] && [ ! -f "$build_dir/CMakeCache.txt" ]; then
    CC=${CC:-clang} CXX=${CXX:-clang++} cmake -S "$source_dir" -B "$build_dir" \
        -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBLOBTREE_SANITIZE=ON -DBLOBTREE_FUZZ=ON \
        >/dev/null || { echo "fuzz.sh: configuring $build_dir failed" >&2; exit 2; }
fi
if ! grep -q '^BLOBTREE_FUZZ:BOOL=ON' "$build_dir/CMakeCache.txt" 2>/dev/null; then
    echo "fuzz.sh: $build_dir is not configured with -DBLOBTREE_FUZZ=ON" >&2
    exit 2
fi
build_targets=()
for t in "${targets[@]}"; do build_targets+=("fuzz_$t"); done
cmake --build "$build_dir" -j"$jobs" --target "${build_targets[@]}" >/dev/null ||
    { echo "fuzz.sh: building ${build_targets[*]} in $build_dir failed" >&2; exit 2; }

work_dir=${WORK_DIR:-$build_dir/fuzz-work}
# Leaks are findings; allocation failures beyond the limit are reported as such (not a hang).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

# run_target T: fuzzes T for $seconds s; prints its summary, and exits 1 if it found something
run_target() {
    local t=$1
    local exe="$build_dir/fuzz/fuzz_$t"
    local corpus="$work_dir/$t/corpus"
    local artifacts="$work_dir/$t/artifacts"
    mkdir -p "$corpus" "$artifacts"
    local seeds
    for seeds in "$source_dir/fuzz/corpus/$t" "$source_dir/fuzz/regressions/$t"; do
        [ -d "$seeds" ] && cp -n "$seeds"/* "$corpus"/ 2>/dev/null
    done
    local log="$work_dir/$t/fuzz.log"
    local mark="$work_dir/$t/.started"
    touch "$mark"
    "$exe" "${seed_option[@]}" -max_total_time="$seconds" -rss_limit_mb="$rss_limit" -timeout="$timeout" \
        -print_final_stats=1 -artifact_prefix="$artifacts/" "$corpus" >"$log" 2>&1
    local rc=$?
    {
        echo "fuzz_$t: ${seconds} s, corpus $corpus, log $log"
        grep -E '^#[0-9]+.*(DONE|pulse)' "$log" | tail -1
        grep -E '^stat::(number_of_executed_units|average_exec_per_sec|peak_rss_mb)' "$log"
    }
    if [ $rc -ne 0 ]; then
        {
            echo "fuzz_$t: FOUND something (exit status $rc); see $log"
            grep -E 'ERROR: |SUMMARY: |^fuzz_|Test unit written to' "$log" | head -20
            find "$artifacts" -type f -newer "$mark" | while read -r f; do
                echo "fuzz_$t: crash file $f (replay: $exe $f)"
            done
        } >&2
        return 1
    fi
    return 0
}

status=0
pids=()
for t in "${targets[@]}"; do
    if [ "$parallel" -le 1 ]; then
        run_target "$t" || status=1
        continue
    fi
    # Each target's summary is printed whole when it ends
    (out=$(run_target "$t" 2>&1); rc=$?; printf '%s\n' "$out"; exit $rc) &
    pids+=($!)
    if [ ${#pids[@]} -ge "$parallel" ]; then
        wait "${pids[0]}" || status=1
        pids=("${pids[@]:1}")
    fi
done
for pid in "${pids[@]}"; do wait "$pid" || status=1; done
exit $status
