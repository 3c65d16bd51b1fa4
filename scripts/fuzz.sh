#!/usr/bin/env bash
# Coverage-guided fuzzing of every parser (docs/fuzzing.md): builds the cargo-fuzz targets in fuzz/
# with the nightly toolchain, then runs each target in turn, from its committed seeds
# (fuzz/seeds/<target>/) plus what earlier runs found (fuzz/corpus/<target>/, git-ignored), and
# prints the executions and crashes per target.
#
#   scripts/fuzz.sh                      30 s per target
#   scripts/fuzz.sh 120                  120 s per target
#   scripts/fuzz.sh --runs 10000000      10 million executions per target, however long it takes
#   scripts/fuzz.sh --record ...         also write the table into docs/fuzzing.md
#   scripts/fuzz.sh 60 map_toml onnx_model    only these targets
#
# A crash stops that target's run; its input is in fuzz/artifacts/<target>/ (reproduce with
# `scripts/fuzz.sh --reproduce FILE TARGET`, which runs it once through the fuzz binary). Fix it, then
# copy the input into fuzz/seeds/<target>/: `cargo test -p depthnav-fuzz-harness` replays it on
# stable from then on. The exit status is 1 when any target crashed.
#
# Environment: FUZZ_TARGET_DIR (default ~/.cache/depthnav-fuzz-target: its own, as the nightly
# and the instrumentation rebuild every crate), FUZZ_NICE (15), FUZZ_RSS_MB (2048 per process),
# FUZZ_TIMEOUT_S (10: one input slower than this is a crash, "timeout").
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"

all_targets=(depth_wire map_toml companion_config train_config onnx_model mavlink_dispatch mavlink_dispatch_signed)
seconds=30 runs="" record="" reproduce="" targets=()
while (($#)); do
    case "$1" in
        --runs) runs="$2"; shift 2 ;;
        --record) record=1; shift ;;
        --reproduce) reproduce="$2"; shift 2 ;;
        -h | --help) sed -n '2,21p' "$0"; exit 0 ;;
        [0-9]*) seconds="$1"; shift ;;
        *) targets+=("$1"); shift ;;
    esac
done
((${#targets[@]})) || targets=("${all_targets[@]}")
for t in "${targets[@]}"; do
    [[ " ${all_targets[*]} " == *" $t "* ]] || { echo "fuzz.sh: no target $t (${all_targets[*]})" >&2; exit 2; }
done

target_dir="${FUZZ_TARGET_DIR:-$HOME/.cache/depthnav-fuzz-target}"
nice_n="${FUZZ_NICE:-15}"
rustup toolchain list | grep -q '^nightly' || {
    echo "fuzz.sh: needs the nightly toolchain: rustup toolchain install nightly" >&2; exit 2
}
command -v cargo-fuzz > /dev/null || nice -n "$nice_n" cargo install cargo-fuzz --locked

echo "== building the fuzz targets (nightly, libFuzzer, debug assertions on) into $target_dir"
# -O -a: optimised, with debug assertions and overflow checks (as the stable tests build).
# -s none: no sanitizer; every crate under test is safe Rust, and AddressSanitizer would cost
# 2-3x the executions. --codegen-units 16: the build of tract, rapier and burn stays in minutes.
build=(cargo +nightly fuzz build -O -a -s none --codegen-units 16 --target-dir "$target_dir")
(cd fuzz && nice -n "$nice_n" "${build[@]}" "${targets[@]:0:$((${#targets[@]} == 1))}")
bin_dir="$target_dir/x86_64-unknown-linux-gnu/release"

if [[ -n "$reproduce" ]]; then
    "$bin_dir/${targets[0]}" "$reproduce"
    exit
fi

common=(-rss_limit_mb="${FUZZ_RSS_MB:-2048}" -timeout="${FUZZ_TIMEOUT_S:-10}" -print_final_stats=1
    -close_fd_mask=1 -max_len=65536)
if [[ -n "$runs" ]]; then limit=(-runs="$runs"); what="$runs executions"; else
    limit=(-max_total_time="$seconds"); what="$seconds s"; fi

rows=() status=0
for t in "${targets[@]}"; do
    corpus="fuzz/corpus/$t" artifacts="fuzz/artifacts/$t"
    mkdir -p "$corpus" "$artifacts"
    before=$(find "$artifacts" -type f | wc -l)
    log="fuzz/artifacts/$t.log"
    echo "== $t: $what (log $log)"
    start=$(date +%s)
    set +e
    nice -n "$nice_n" "$bin_dir/$t" "$corpus" "fuzz/seeds/$t" "${limit[@]}" "${common[@]}" \
        -artifact_prefix="$artifacts/" > "$log" 2>&1
    rc=$?
    set -e
    elapsed=$(($(date +%s) - start))
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    crashes=$(($(find "$artifacts" -type f | wc -l) - before))
    if ((rc != 0 && crashes == 0)); then crashes="? (exit $rc)"; fi
    ((rc == 0)) || status=1
    corpus_n=$(find "$corpus" -type f | wc -l)
    rate=$(( ${execs:-0} / (elapsed > 0 ? elapsed : 1) ))
    rows+=("| \`$t\` | ${execs:-?} | $elapsed s | $rate | $corpus_n | $crashes |")
    echo "   ${execs:-?} executions in $elapsed s, $crashes crashes"
    ((rc == 0)) || grep -m 20 -E "panicked|ERROR|SUMMARY|Test unit written" "$log" | sed 's/^/   /'
done

table="| target | executions | time | exec/s | corpus files | crashes |
|---|---|---|---|---|---|
$(printf '%s\n' "${rows[@]}")"
when="$(date -u +%Y-%m-%d), \`scripts/fuzz.sh $( [[ -n $runs ]] && echo "--runs $runs" || echo "$seconds")\`, \
$(nproc) cores shared, nice $nice_n, $(rustup run nightly rustc --version | cut -d' ' -f2-3)"
echo
echo "$when"
echo "$table"
if [[ -n "$record" ]]; then
    doc=docs/fuzzing.md
    block="<!-- fuzz-results:start -->
$when:

$table
<!-- fuzz-results:end -->"
    BLOCK="$block" perl -0pi -e 's/<!-- fuzz-results:start -->.*<!-- fuzz-results:end -->/$ENV{BLOCK}/s' "$doc"
    echo "written to $doc"
fi
exit "$status"
