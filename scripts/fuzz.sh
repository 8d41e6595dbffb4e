#!/usr/bin/env bash
# Run one of muplace's cargo-fuzz targets for a bounded time (issue #8; see docs/fuzzing.md).
#
#   bash scripts/fuzz.sh spec 600     # spec parsing + evaluation, 10 minutes
#   bash scripts/fuzz.sh mesh 600     # mesh loading (STL/OBJ) + sampling, 10 minutes
#
# Arguments: TARGET (spec | mesh), SECONDS (default 600). Environment: FUZZ_SANITIZER (default none; address
# works too, about half as fast), FUZZ_ARGS (extra libFuzzer flags), RAYON_NUM_THREADS (default 1).
#
# Works on the stable toolchain: RUSTC_BOOTSTRAP=1 lets it take cargo-fuzz's nightly flags. Installs cargo-fuzz
# when it is missing. One job, one worker, niced, 2 GB RSS and 10 s per input. The corpus (fuzz/corpus/TARGET)
# is seeded on every run from examples/, tests/bad-specs/ and fuzz/seeds/, and kept between runs; crashes land
# in fuzz/artifacts/TARGET. Exit status: 0 when the run ended without a crash, 1 when it found one.
set -euo pipefail

target=${1:-}
seconds=${2:-600}
case "$target" in
    spec | mesh) ;;
    *)
        echo "usage: bash scripts/fuzz.sh spec|mesh [SECONDS]" >&2
        exit 2
        ;;
esac
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
    echo "SECONDS must be a whole number > 0, found '$seconds'" >&2
    exit 2
fi

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
fuzz="$root/fuzz"
corpus="$fuzz/corpus/$target"
artifacts="$fuzz/artifacts/$target"
export RUSTC_BOOTSTRAP=1
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}

if ! cargo fuzz --version > /dev/null 2>&1; then
    echo "installing cargo-fuzz (cargo install cargo-fuzz --locked)" >&2
    cargo install cargo-fuzz --locked
fi

mkdir -p "$corpus" "$artifacts"
case "$target" in
    spec) cp "$root"/examples/*.toml "$root"/tests/bad-specs/*.toml "$fuzz"/seeds/spec/*.toml "$corpus"/ ;;
    mesh) cp "$root"/tests/bad-specs/meshes/* "$fuzz"/seeds/mesh/* "$corpus"/ ;;
esac

build=(--fuzz-dir "$fuzz" --target-dir "$fuzz/target" --sanitizer "${FUZZ_SANITIZER:-none}")
nice -n 10 cargo fuzz build "${build[@]}" "$target"

findings() { find "$artifacts" -type f \( -name 'crash-*' -o -name 'timeout-*' -o -name 'oom-*' -o -name 'leak-*' \) | wc -l; }
before=$(findings)
started=$(date -u +%Y-%m-%dT%H:%M:%SZ)
t0=$(date +%s)
# libFuzzer in jobs mode writes the job's output to fuzz-0.log in the working folder: keep it with the artifacts.
cd "$artifacts"
rm -f fuzz-0.log
status=0
# shellcheck disable=SC2086 # FUZZ_ARGS is a list of flags
nice -n 10 cargo fuzz run "${build[@]}" "$target" "$corpus" -- \
    -max_total_time="$seconds" -jobs=1 -workers=1 -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
    -dict="$fuzz/$target.dict" \
    ${FUZZ_ARGS:-} || status=$?
t1=$(date +%s)
log="$artifacts/fuzz-0.log"
[ -f "$log" ] && cp "$log" "$artifacts/last-run.log"
after=$(findings)

echo
echo "== fuzz target '$target': started $started, ran $((t1 - t0)) s (asked for $seconds s)"
if [ -f "$log" ]; then
    grep -E '^(#[0-9]+[[:space:]]+DONE|Done [0-9]+ runs|stat::)' "$log" || true
    grep -E '^(==[0-9]+==|thread .* panicked|SUMMARY|artifact_prefix|Test unit written)' "$log" || true
fi
echo "corpus: $(find "$corpus" -type f | wc -l) files, $(du -sh --apparent-size "$corpus" | cut -f1)"
echo "artifacts (crash-/timeout-/oom-/leak-): $after ($((after - before)) new) in $artifacts"
echo "libFuzzer exit status: $status"
if [ "$status" -ne 0 ] || [ "$((after - before))" -gt 0 ] || { [ -f "$log" ] && grep -q 'deadly signal\|==ERROR\|panicked' "$log"; }; then
    echo "FOUND A CRASH: see $log and the artifacts above" >&2
    exit 1
fi
