//! Open defect, found by a 10^4-cycle run of the paper's bed at the literal
//! setting (pipelines/paper-literal-eps0.05.toml with cycles = 10000):
//! under the passes reading of the stabilization, cycle 5271, the settle of
//! sphere 668 took 1003 segments (past `RESCUE_AFTER`) and came to rest on
//! 912, 961 and 1256 with its centre 0.0237 inside 961. The bed before that
//! settle is stored to the bit (`data/rescue_rolls_into_a_support.txt`, by
//! `cargo run --release -p runner --example replay_cycle -- CHECKPOINT 5271
//! 1 0.05 0.01 0.01 passes trace`). Ignored until the kernel is fixed: the
//! test states what must hold.

mod common;
use common::*;
use packing_core::{CellGrid, Settler};

#[test]
#[ignore = "open defect: the rescue of a long settle ends inside a support"]
fn a_long_settle_never_ends_inside_a_support() {
    let mut p = stored_bed(include_str!("data/rescue_rolls_into_a_support.txt"));
    let mut g = CellGrid::from_positions(p.bbox, 1.0, &p.pos);
    let mut s = Settler::new();
    s.guard_projection(true);
    let mut tie = || 0.5;
    let out = s.settle(&mut p, &mut g, 668, &mut tie);
    println!("{out:?}");
    if out.is_ok() {
        assert_rests(&p, 668);
    }
}
