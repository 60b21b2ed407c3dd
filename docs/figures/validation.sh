#!/usr/bin/env bash
# The figures of docs/validation.md: phi and c against cycles of seed 1 of
# the shipped paper scenes' setting (pipelines/sweeps/paper-end.toml, run
# first where missing: about 20 minutes on one core), drawn by `powder plot`
# from the run's small tables, which are copied to
# docs/figures/validation/source/ so that the committed images can be drawn
# again from them alone.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release -p runner --bin powder
bin="${CARGO_TARGET_DIR:-target}/release/powder"
"$bin" sweep pipelines/sweeps/paper-end.toml
out=docs/figures/validation
for eps in 0.05 0.5; do
    run="$(python3 - "$eps" <<'PY'
import glob, json, sys
for m in glob.glob("data/sweeps/paper-end/runs/*/manifest.json"):
    s = json.load(open(m))
    s = s.get("scene", s)
    if s["seed"] == 1 and s["stages"][0]["eps"] == float(sys.argv[1]):
        print(m.rsplit("/", 1)[0])
PY
)"
    src="$out/source/eps$eps"
    rm -rf "$src" "$out/eps$eps"
    mkdir -p "$src/analysis"
    cp "$run/manifest.json" "$run/cycles.parquet" "$src/"
    cp "$run/analysis/steady.parquet" "$src/analysis/"
    "$bin" plot "$src" --out "$out/eps$eps" 2>/dev/null
done
