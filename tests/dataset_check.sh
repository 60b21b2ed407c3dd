#!/usr/bin/env bash
# Reads the quick sweep's dataset with pyarrow, polars and duckdb, one call
# per table each (tests/dataset_check.py). The readers go into a virtual
# environment in the cache folder, made once.
#
#   tests/dataset_check.sh [POWDER_BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-${CARGO_TARGET_DIR:-target}/debug/powder}"
venv="${POWDER_VENV:-$HOME/.cache/powder/venv}"
if ! "$venv/bin/python" -c "import pyarrow, polars, duckdb" 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check pyarrow polars duckdb
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$bin" sweep pipelines/sweeps/quick.toml --out "$work/quick" --progress plain 2>/dev/null
"$venv/bin/python" tests/dataset_check.py "$work/quick"
