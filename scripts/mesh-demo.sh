#!/usr/bin/env bash
# The main job on a bundled fixture: install what is missing, build, mesh, print the summary.
#   bash scripts/mesh-demo.sh [IN.stl [OUT.vtu]]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-deps.sh
cargo build --release --quiet
in="${1:-fixtures/cylinder.stl}"
out="${2:-target/demo/$(basename "${in%.*}").vtu}"
mkdir -p "$(dirname "$out")"
set +e
./target/release/hexsculpt mesh "$in" -o "$out" --report "${out%.*}.json"
code=$?
set -e
echo "report: ${out%.*}.json, quality page: ${out%.*}.html"
# Exit 3 means the mesh was written but has inverted hexes: the summary says so; show it, pass.
[ "$code" = 0 ] || [ "$code" = 3 ] || exit "$code"
