#!/usr/bin/env bash
# `just figures`: the figures of the shipped paper run (pipelines/paper-eps0.5.toml)
# and of the paper's intensity sweep (pipelines/sweeps/paper-intensity.toml),
# drawn by `powder plot` from their stored tables, as SVG and PNG, into
# data/runs/paper-eps0.5-seed1/figures and data/sweeps/paper-intensity/figures.
# Whatever is missing or stale is run first (the run takes about a minute,
# the sweep about 45 minutes on two cores, each consolidation run to its end;
# both are skipped when complete).
#
# It then copies the few small tables the README's figures are drawn from
# into docs/figures/source/ and draws docs/figures/*.svg from them: the
# committed images are the command's output, and tests/plot.rs checks that
# `powder plot` on the committed sources reproduces them byte for byte.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release -p runner --bin powder
bin="${CARGO_TARGET_DIR:-target}/release/powder"
run=data/runs/paper-eps0.5-seed1
sweep=data/sweeps/paper-intensity
if [ ! -f "$run/cycles.parquet" ]; then
    "$bin" run pipelines/paper-eps0.5.toml --out "$run"
fi
"$bin" analyze "$run"
"$bin" sweep pipelines/sweeps/paper-intensity.toml --out "$sweep"
for f in svg png; do
    "$bin" plot "$run" --format "$f"
    "$bin" plot "$sweep" --format "$f"
done
src=docs/figures/source
rm -rf "$src"
mkdir -p "$src/paper-eps0.5/analysis" "$src/paper-intensity"
cp "$run/manifest.json" "$run/cycles.parquet" "$src/paper-eps0.5/"
cp "$run/analysis/steady.parquet" "$run/analysis/hole_slice.parquet" "$src/paper-eps0.5/analysis/"
cp "$sweep/points.parquet" "$sweep/summary.parquet" "$src/paper-intensity/"
rm -f docs/figures/*.svg
# (They skip the figures whose tables were not copied, saying so.)
"$bin" plot "$src/paper-eps0.5" --out docs/figures 2>/dev/null
"$bin" plot "$src/paper-intensity" --out docs/figures 2>/dev/null
