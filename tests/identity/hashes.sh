#!/usr/bin/env bash
# Content hashes of everything the paper scenes at the literal setting
# (pipelines/paper-literal-*.toml) and the scene without Monte Carlo produce: frames.parquet,
# cycles.parquet and every analysis table, for a refactoring that must not
# change a byte. Run it on the code before and after and diff the outputs:
#
#   tests/identity/hashes.sh [POWDER_BINARY] > after.txt
#   diff tests/identity/paper-scenes.sha256 after.txt
#
# timings.parquet holds wall-clock seconds and is left out. Takes about two
# minutes with a release or test-profile binary (the physics is optimized in
# both). With STABILIZATION=queue (or passes) every stage of the scenes
# takes that reading of the stabilization rule instead of its own;
# paper-scenes-queue.sha256 is the baseline of STABILIZATION=queue.
# (The queue's frames hold the same columns, bit for bit, as before the
# choice existed; the files differ by the scene in their metadata.)
# SCENES="a.toml b.toml" hashes those scenes instead: paper-scenes-end.sha256
# is the baseline of the shipped paper scenes, SCENES="pipelines/paper-eps0.05.toml
# pipelines/paper-eps0.5.toml" (some fifteen minutes: each consolidation
# runs to its end, and the eps = 0.05 scene runs 300 cycles).
set -euo pipefail
cd "$(dirname "$0")/../.."
bin="${1:-target/release/powder}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
scenes="${SCENES:-pipelines/paper-literal-eps0.05.toml pipelines/paper-literal-eps0.5.toml pipelines/no-mc-eps0.5.toml}"
for scene in $scenes; do
    name="$(basename "$scene" .toml)"
    if [ -n "${STABILIZATION:-}" ]; then
        sed -e '/^stabilization *=/d' -e "s/^\[\[stage\]\]/[[stage]]\nstabilization = \"$STABILIZATION\"/" "$scene" > "$work/$name.toml"
        scene="$work/$name.toml"
    fi
    "$bin" run "$scene" --out "$work/$name" >/dev/null 2>&1
    "$bin" analyze "$work/$name" >/dev/null 2>&1
    (cd "$work" && sha256sum "$name/frames.parquet" "$name/cycles.parquet" "$name"/analysis/*.parquet)
done
