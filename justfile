# The user's verbs. Plain cargo works too: see README.md.

# Deposit the paper's default bed, verify it and measure it.
deposit *ARGS:
    cargo run --release -- deposit {{ARGS}}

# Run a scene (deposit + shake cycles), e.g. `just run pipelines/quickstart.toml`.
run SCENE *ARGS:
    cargo run --release -- run {{SCENE}} {{ARGS}}

# Measure a finished run (every pass, only what is stale), e.g.
# `just analyze data/runs/paper-eps0.5-seed1`.
analyze RUN *ARGS:
    cargo run --release -- analyze {{RUN}} {{ARGS}}

# Run a sweep (every point, only what is stale) into data/sweeps/<name>/,
# e.g. `just sweep pipelines/sweeps/quick.toml`.
sweep SWEEP *ARGS:
    cargo run --release -- sweep {{SWEEP}} {{ARGS}}

# The quick sweep on a real single-node Slurm (installs slurm-wlm and munge
# with apt if missing; leaves no daemon running), compared with a local one.
slurm-test:
    # The binary the tests build (a plain `cargo build` of it resolves other
    # features and would rebuild half the dependencies after `cargo test`).
    cargo test --workspace --no-run
    tests/slurm/slurm_test.sh

# Execute notebooks/explore.ipynb headlessly against the quick sweep's
# dataset (made first if missing); fails if a cell fails.
notebook *ROOT:
    notebooks/run.sh {{ROOT}}

# Draw the figures of the shipped paper run and intensity sweep (running
# what is missing), and the README's figures in docs/figures/ from the small
# tables copied to docs/figures/source/.
figures:
    docs/figures/make.sh

# Draw the figures of a run or of a sweep's dataset, e.g.
# `just plot data/runs/paper-eps0.5-seed1` (add `--format png` for bitmaps).
plot INPUT *ARGS:
    cargo run --release -- plot {{INPUT}} {{ARGS}}

# The accuracy study (issue #12): the sweep of the Monte Carlo's knobs, the
# same scenes without Monte Carlo, then the report (accuracy.parquet and
# figures in data/sweeps/accuracy/).
accuracy:
    cargo run --release -- sweep pipelines/sweeps/accuracy.toml
    cargo run --release -- sweep pipelines/sweeps/accuracy-nomc.toml
    cargo run --release -- sweep pipelines/sweeps/accuracy-size.toml
    cargo run --release -- sweep pipelines/sweeps/accuracy-extend.toml
    cargo run --release -- report accuracy data/sweeps/accuracy --no-mc data/sweeps/accuracy-nomc --size data/sweeps/accuracy-size --also data/sweeps/accuracy-extend
    cargo run --release -- sweep pipelines/sweeps/accuracy-long.toml
    cargo run --release -- report accuracy data/sweeps/accuracy-long

# The shake cycle against the bed's size (issue #14, docs/scale.md): per N
# (default 1300 20000 100000), the deposit, the dilation, the consolidation's
# trials per second serial and by the checkerboard, the stabilization, a
# cycle's seconds at the paper's setting and the peak memory. Add
# `--paper-stop` for consolidations to the paper's stop, `--threads T`.
scale *ARGS:
    cargo run --release -p shake-sim --example scale -- {{ARGS}}

# Verify a stored configuration.
verify FILE:
    cargo run --release -- verify {{FILE}}

# The test suite CI runs.
test:
    cargo test --workspace

# Slow statistical validations (ignored in the default run).
validate:
    cargo test --release -p runner --test validate_steady_state -- --ignored

# The stabilization soak: both readings, five intensities, with and without
# lateral shifts and Monte Carlo, 5,120 cycles of unit spheres and 6,144
# with sizes, every one checked.
soak:
    cargo test -p shake-sim --test soak -- --ignored --nocapture

# Kill `powder run` and `powder analyze` at every crash point and at random
# moments, make every write fail, and fill a tmpfs at many sizes (mounting
# needs root); each must resume to an uninterrupted run's bytes.
crash-test:
    cargo test -p runner --test crash_points -- --ignored --nocapture

# The long fuzzing campaign over everything powder reads (tests/fuzz.rs):
# 100,000 inputs per target (the default suite runs a few dozen; the target
# that runs the binary in a subprocess gets a fiftieth). Another seed:
# `POWDER_PROPTEST_SEED=7 just fuzz`; fewer cases: `just fuzz 10000`.
fuzz CASES="100000":
    PROPTEST_CASES={{CASES}} cargo test -p runner --test fuzz -- --test-threads 1

# Criterion benchmarks of the hot loops.
bench:
    cargo bench --workspace

# Format and lint.
lint:
    RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace
    cargo fmt --all -- --check
    cargo clippy --workspace --all-targets -- -D warnings
