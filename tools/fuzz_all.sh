#!/bin/sh
# One fuzz campaign per target, one after the other (each on one core, at
# the lowest priority): SECONDS per target (default 600), the targets named
# or all. New inputs go to fuzz/corpus/<target>/, crashes to
# fuzz/artifacts/<target>/, each run's log and figures to fuzz/logs/.
# Needs the nightly toolchain and cargo-fuzz (cargo install cargo-fuzz).
set -eu
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-600}
[ $# -gt 0 ] && shift
TARGETS=${*:-$(ls fuzz/fuzz_targets | sed 's/\.rs$//')}
cargo +nightly fuzz build -s none
BIN=fuzz/target/x86_64-unknown-linux-gnu/release
mkdir -p fuzz/logs
for t in $TARGETS; do
    mkdir -p "fuzz/corpus/$t" "fuzz/artifacts/$t"
    seeds=""
    [ -d "fuzz/seeds/$t" ] && seeds="fuzz/seeds/$t"
    start=$(date +%s)
    status=0
    nice -n 19 "$BIN/$t" "fuzz/corpus/$t" $seeds \
        -timeout=10 -rss_limit_mb=2048 -max_total_time="$SECONDS_PER_TARGET" \
        -print_final_stats=1 -artifact_prefix="fuzz/artifacts/$t/" \
        > "fuzz/logs/$t.log" 2>&1 || status=$?
    end=$(date +%s)
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "fuzz/logs/$t.log" | grep -o '[0-9]*$' || echo "?")
    echo "$t: status $status, $((end - start)) s, $execs executions, corpus $(ls "fuzz/corpus/$t" | wc -l) files" | tee -a fuzz/logs/summary.txt
done
