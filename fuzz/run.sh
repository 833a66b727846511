#!/usr/bin/env bash
# Builds a Rust fuzz target with SanitizerCoverage on stable Rust and runs libFuzzer on it.
#   fuzz/run.sh TARGET [libFuzzer options]     e.g. fuzz/run.sh demos_reader -runs=1000000 -timeout=1
# Seeds: fuzz/corpus/TARGET (committed); the growing corpus: fuzz/work/TARGET (ignored);
# crashes: fuzz/work/artifacts/TARGET-* (copy them to fuzz/regressions/TARGET and add a test).
set -euo pipefail
cd "$(dirname "$0")"
target=$1
shift
export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing"
triple=$(rustc -vV | sed -n "s/^host: //p")
# --target keeps the coverage flags off build scripts and proc macros.
cargo build --release --quiet --target "$triple" --bin "$target"
mkdir -p "work/$target" work/artifacts
exec "target/$triple/release/$target" "work/$target" "corpus/$target" \
    -artifact_prefix="work/artifacts/$target-" "$@"
