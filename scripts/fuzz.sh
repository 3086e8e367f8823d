#!/usr/bin/env bash
# Fuzz the input paths: the STL reader, repair + feature extraction, and a coarse end-to-end mesh.
#   bash scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]     (default 30 s, all three targets)
# Seeds: the fixtures and the structured mutations of `cargo run --example fuzz_seeds`. A crash
# stops the run and leaves the input in fuzz/artifacts/; check it in under fixtures/fuzz/ with a
# name that says what it exercises, and tests/suite/fuzz_regressions.rs runs it from then on.
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-30}"
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(stl_reader repair_features mesh_coarse)
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --version 0.13.2 --locked
# cargo fuzz needs nightly-only flags; the machine's stable compiler accepts them with
# RUSTC_BOOTSTRAP. No sanitizer: the C++ is not instrumented (build.rs compiles it), and the Rust
# outside the bridge is safe; the targets look for panics, aborts, hangs and runaway memory.
# AddressSanitizer made the build take 5.3 minutes instead of 3.7.
export RUSTC_BOOTSTRAP=1
seeds=target/fuzz-seeds
cargo run --release --quiet --example fuzz_seeds "$seeds"
(cd fuzz && cargo fuzz build -O -s none)
for t in "${targets[@]}"; do
  corpus="target/fuzz-corpus/$t"
  mkdir -p "$corpus"
  cp -n "$seeds"/* fixtures/*.stl "$corpus"/
  echo "fuzzing $t for $secs s"
  (cd fuzz && cargo fuzz run -O -s none "$t" "../$corpus" -- -max_total_time="$secs" -max_len=100000 -timeout=20 \
      -print_final_stats=1 2>&1 | grep -E "^(Done|stat::number_of_executed_units)|panicked|ERROR|SUMMARY" || true)
  if ls fuzz/artifacts/"$t"/* >/dev/null 2>&1; then
    echo "fuzz target $t found a failing input: fuzz/artifacts/$t/" >&2
    exit 1
  fi
done
