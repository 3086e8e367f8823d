#!/usr/bin/env bash
# The corpus benchmark (not a test): generate the seeded corpus if it is not there, mesh every part
# at the default size, check each mesh with the independent checker and print one distribution
# table per half and family, the worst parts, and JSON.
#
#   bash scripts/corpus.sh                      # the generated corpus (322 parts) in target/corpus
#   bash scripts/corpus.sh --half test          # one half only
#   bash scripts/corpus.sh --dir ../shared/models --out target/models-results   # any folder of STLs
#   bash scripts/corpus.sh --invariance         # also each part moved and shuffled
#
# Options after these go to scripts/corpus/run.py (--jobs, --cells, --timeout, --only, --keep,
# --fresh); see `python3 scripts/corpus/run.py --help`. Needs the checker beside the checkout
# (../shared/tools, set up in CHECK_VENV, default /tmp/check-venv) and, to generate, build123d
# (installed into target/corpus-venv, about 900 MB, once).
set -euo pipefail
cd "$(dirname "$0")/.."
dir=target/corpus
args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --dir) dir="$2"; shift 2 ;;
    *) args+=("$1"); shift ;;
  esac
done
bash scripts/ensure-deps.sh
cargo build --release --locked --quiet
if [ "$dir" = target/corpus ] && [ ! -f target/corpus/manifest.json ]; then
  bash scripts/corpus/venv.sh target/corpus-venv
  target/corpus-venv/bin/python scripts/corpus/generate.py target/corpus
fi
export CHECK_VENV="${CHECK_VENV:-/tmp/check-venv}"
if [ ! -x "$CHECK_VENV/bin/python" ]; then
  [ -f ../shared/tools/setup.sh ] || { echo "error: the mesh checker ../shared/tools is not beside this checkout" >&2; exit 1; }
  bash ../shared/tools/setup.sh >&2
fi
python3 scripts/corpus/run.py "$dir" --check-python "$CHECK_VENV/bin/python" --checker ../shared/tools/check_mesh.py "${args[@]}"
