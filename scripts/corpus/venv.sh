#!/usr/bin/env bash
# A Python venv with the corpus generator's CAD kernel (build123d over OpenCASCADE), pinned so that
# a seed gives the same parts on any machine. Usage: bash scripts/corpus/venv.sh DIR
set -euo pipefail
venv="$1"
here="$(cd "$(dirname "$0")" && pwd)"
if ! "$venv/bin/python" -c "import build123d" >/dev/null 2>&1; then
  echo "creating $venv with build123d (about 900 MB, a minute or two)" >&2
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q -r "$here/requirements.txt"
fi
