#!/usr/bin/env bash
# The VTK export read back by VTK itself: a small run (pipelines/quickstart.toml),
# analyzed and exported with `powder export --format vtk`, then every array
# of every file compared with the run's Parquet tables by VTK's XML reader
# (tests/vtk_check.py). The reader (the `vtk` wheel) goes into the virtual
# environment of tests/dataset_check.sh, in the cache folder.
#
#   tests/vtk_check.sh [POWDER_BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-${CARGO_TARGET_DIR:-target}/debug/powder}"
venv="${POWDER_VENV:-$HOME/.cache/powder/venv}"
if ! "$venv/bin/python" -c "import vtk, pyarrow, numpy" 2>/dev/null; then
    [ -x "$venv/bin/python" ] || python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check vtk pyarrow numpy
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$bin" run pipelines/quickstart.toml --out "$work/run" > /dev/null
"$bin" analyze "$work/run" --pass coordination --pass bridge_tracks > /dev/null
"$bin" export "$work/run" --format vtk --out "$work/vtk"
"$venv/bin/python" tests/vtk_check.py "$work/run" "$work/vtk"
