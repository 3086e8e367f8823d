#!/usr/bin/env bash
# Mutation check of the code every decision rests on: the exact predicates, hex validation and
# the quality measures. cargo-mutants changes one operator, constant or function body at a time
# and runs the tests that cover the file; a mutant that no test notices ("missed") is a hole in
# the tests. Not part of CI: each mutant is a rebuild and a test run (about 20 s here), some 400
# in all. Usage: bash scripts/mutants.sh [predicates|validate|sj|quality]... (default: predicates,
# validate and quality; sj is the scaled Jacobian's part of quality);
# results in target/mutants/NAME/mutants.out (caught.txt, missed.txt, outcomes.json).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo-mutants >/dev/null 2>&1 || cargo install --locked cargo-mutants
export HEXSCULPT_PYTHON="${HEXSCULPT_PYTHON:-$PWD/target/test-venv/bin/python}"
# file, function filter, test filter: the unit tests of the module, and the suite's tests of it.
run() {
  local name=$1 file=$2 re=$3 tests=$4
  cargo mutants -f "$file" ${re:+-F "$re"} -j 1 --timeout 120 --build-timeout 900 -o "target/mutants/$name" \
    --cargo-test-arg=--lib --cargo-test-arg=--test --cargo-test-arg=suite -- -- $tests
}
for what in "${@:-predicates validate quality}"; do
  for w in $what; do
    case $w in
      predicates) run predicates src/predicates.rs "" "predicates::" ;;
      validate) run validate src/hex/mesh.rs 'HexMesh::validate|meet_properly' "mesh::" ;;
      sj) run sj src/quality.rs 'scaled_jacobian|hex_frame_value|frame_value|frame_min|hex_frame_corners|shortest_hex_edge' "quality::" ;;
      quality) run quality src/quality.rs "" "quality::" ;;
      *) echo "unknown: $w (predicates, validate, sj or quality)" >&2; exit 2 ;;
    esac
  done
done
