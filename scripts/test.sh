#!/usr/bin/env bash
# The test suite: install what is missing, check formatting, build and run every test.
# Besides the build dependencies, the tests use real clients of hexsculpt's output: CalculiX
# (Debian's calculix-ccx) solves a meshed bracket; meshio, netCDF4 and gmsh (PyPI, in a venv
# under target/) read every written format back; a subset of the generated corpus (build123d,
# in another venv under target/) is meshed with quality floors. Fuzzing is not part of it: it
# builds the crate a second time with coverage instrumentation (3.3 minutes on 2 cores, half the
# budget of a CI run) and explores rather than checks; `bash scripts/fuzz.sh` runs it, and the
# inputs it has found run here as tests (tests/suite/fuzz_regressions.rs).
set -euo pipefail
cd "$(dirname "$0")/.."
started=$SECONDS
# HEXSCULPT_CACHE, if set, is a folder kept between runs on one machine (CI sets it): the build
# products and both venvs go there instead of under target/, so a fresh clone reuses what an
# earlier run on the machine built (the crate itself is still compiled again: its path differs).
cache="${HEXSCULPT_CACHE:-$PWD/target}"
mkdir -p "$cache"
if [ -n "${HEXSCULPT_CACHE:-}" ]; then
  export CARGO_TARGET_DIR="$cache/target"
fi
bash scripts/ensure-deps.sh
if ! command -v ccx >/dev/null 2>&1; then
  echo "installing calculix-ccx" >&2
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq calculix-ccx >/dev/null \
    || { DEBIAN_FRONTEND=noninteractive $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq calculix-ccx >/dev/null; }
fi
venv="$cache/test-venv"
if ! "$venv/bin/python" -c "import meshio, netCDF4, gmsh" >/dev/null 2>&1; then
  echo "creating $venv with meshio, netCDF4 and gmsh" >&2
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q "meshio==5.3.5" "netCDF4==1.7.2" "gmsh==4.15.2"
fi
export HEXSCULPT_PYTHON="$venv/bin/python"
# The corpus subset tests/suite/corpus.rs meshes: generated with the corpus generator's CAD kernel
# (build123d, in a venv of its own), again whenever the generator, its pinned versions or the list
# change (a hash of the three, not their dates: a fresh clone's files are all new).
ci_parts=scripts/corpus/ci-parts.txt
corpus="$cache/corpus-ci"
stamp="$(cat scripts/corpus/generate.py scripts/corpus/requirements.txt "$ci_parts" | sha256sum | cut -c1-16)"
if [ ! -f "$corpus/manifest.json" ] || [ "$(cat "$corpus/.inputs" 2>/dev/null)" != "$stamp" ]; then
  bash scripts/corpus/venv.sh "$cache/corpus-venv"
  rm -rf "$corpus"
  "$cache/corpus-venv/bin/python" scripts/corpus/generate.py "$corpus" \
    --only "$(grep -v '^#' "$ci_parts" | awk 'NF {print $1}' | paste -sd, -)"
  echo "$stamp" > "$corpus/.inputs"
fi
export HEXSCULPT_CORPUS_CI="$corpus"
if cargo fmt --version >/dev/null 2>&1; then
  cargo fmt --all -- --check
fi
# Files under 800 lines, functions under 150, no import circle between modules.
python3 scripts/structure.py
echo "set-up done in $((SECONDS - started)) s" >&2
# Four tests at a time on two cores: a test's meshing is parallel in some stages and sequential in
# others, and with two at a time the cores stood idle a third of the run (the suite took 535 s,
# 421 s with four).
cargo test --release --locked -- --test-threads=4
echo "set-up, build and tests in $((SECONDS - started)) s" >&2
