#!/usr/bin/env bash
# Executes notebooks/explore.ipynb headlessly against a sweep's dataset
# (default: the quick sweep, made first); fails if a cell fails. The
# notebook's requirements go into a virtual environment in the cache folder.
#
#   notebooks/run.sh [SWEEP_ROOT]        (just notebook)
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${POWDER_NB_VENV:-$HOME/.cache/powder/nbvenv}"
if ! "$venv/bin/python" -c "import polars, matplotlib, nbconvert" 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check -r notebooks/requirements.txt
fi
root="${1:-data/sweeps/quick}"
if [ ! -f "$root/summary.parquet" ]; then
    cargo run --release -- sweep pipelines/sweeps/quick.toml --out "$root" --progress plain
fi
root="$(realpath "$root")"
out="$(mktemp -d)"
POWDER_SWEEP="$root" "$venv/bin/jupyter" nbconvert --to notebook --execute notebooks/explore.ipynb \
    --output-dir "$out" --output explore-executed.ipynb
echo "notebook: every cell ran; figures in $root/figures/notebook, executed notebook $out/explore-executed.ipynb"
