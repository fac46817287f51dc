#!/usr/bin/env bash
# run.sh DIR SECONDS TARGET... — runs each libFuzzer target DIR/fuzz_TARGET
# for SECONDS from its seeds (tests/fuzz/corpus/TARGET, read only; what it
# finds goes to WORK/corpus/TARGET, WORK being $FUZZ_WORK or DIR), with
# ASan, UBSan and leak detection, a 1 s per-input timeout and a 2 GiB
# memory limit.  Prints one line per
# target, "fuzz TARGET: N execs in S s, ...", and the total as
# fuzz_execs_total=N; fails on the first crash, hang, leak, sanitizer report
# or broken contract (the input is kept in WORK/artifacts, the log in
# WORK/TARGET.log).  One target at a time: the machine is shared.
set -uo pipefail
dir=$1
seconds=$2
shift 2
work=${FUZZ_WORK:-$dir}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$work/artifacts"
total=0
status=0
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# A timeout is libFuzzer's wall clock: on a loaded machine a process can
# stall a second without any fault of its input.  Such an input is replayed
# three times under the same limit; if it always finishes, the timeout is
# reported as not reproducible and fuzzing goes on for the time left; a
# timeout that replays is a hang and fails the run.
replays_fine() {
    local binary=$1 input=$2 k
    for k in 1 2 3; do
        "$binary" -timeout=1 "$input" > /dev/null 2>&1 || return 1
    done
}

for target in "$@"; do
    corpus="$work/corpus/$target"
    mkdir -p "$corpus"
    log="$work/$target.log"
    left=$seconds
    execs=0
    spurious=0
    rc=0
    while [ "$left" -gt 0 ]; do
        start=$(date +%s)
        "$dir/fuzz_$target" -max_total_time="$left" -timeout=1 -rss_limit_mb=2048 -max_len=4096 \
            -print_final_stats=1 -artifact_prefix="$work/artifacts/$target-" \
            "$corpus" "$here/corpus/$target" > "$log" 2>&1
        rc=$?
        n=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
        if [ -z "$n" ]; then
            # a timeout's log has no final stats: the last status line's count
            n=$(grep -oE '^#[0-9]+' "$log" | tail -1 | tr -d '#')
        fi
        execs=$((execs + ${n:-0}))
        artifact=$(sed -n 's/.*Test unit written to //p' "$log" | tail -1)
        if [ $rc -ne 0 ] && grep -q "libFuzzer: timeout" "$log" && [ -n "$artifact" ] &&
            replays_fine "$dir/fuzz_$target" "$artifact"; then
            spurious=$((spurious + 1))
            mv "$artifact" "$artifact.not-reproducible"
            left=$((left - ($(date +%s) - start)))
            rc=0
            continue
        fi
        break
    done
    total=$((total + execs))
    if [ $rc -ne 0 ]; then
        echo "fuzz $target: FAILED (exit $rc) after $execs execs; log $log:" >&2
        grep -E "ERROR|SUMMARY|contract broken|runtime error|Test unit written" "$log" | head -20 >&2
        status=1
        break
    fi
    note=""
    [ $spurious -gt 0 ] && note=" ($spurious timeouts not reproducible: replayed 3 times under 1 s each)"
    echo "fuzz $target: $execs execs in $seconds s, corpus $(ls "$corpus" | wc -l) inputs, 0 crashes, 0 hangs, 0 leaks$note"
done
echo "fuzz_execs_total=$total"
exit $status
