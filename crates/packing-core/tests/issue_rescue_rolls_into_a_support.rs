//! A defect found by a 10^4-cycle run of the paper's bed at the literal
//! setting (pipelines/paper-literal-eps0.05.toml with cycles = 10000):
//! under the passes reading of the stabilization, cycle 5271, the settle of
//! sphere 668 took 1003 segments (past `RESCUE_AFTER`) and came to rest on
//! 912, 961 and 1256 with its centre 0.0237 inside 961. The bed before that
//! settle is stored to the bit (`data/rescue_rolls_into_a_support.txt`, by
//! `cargo run --release -p runner --example replay_cycle -- CHECKPOINT 5271
//! 1 0.05 0.01 0.01 passes trace`). The sphere sat where the reaction of
//! 1256 vanishes (the roll on 961 alone was "into 1256" by 2.8e-11 to first
//! order); the steepest descent kept choosing the roll on both, which leads
//! nowhere; the rescue excluded it, found no other way down, and took a
//! horizontal escape whose face was a free fall, into 961. The physical
//! descent now judges that roll on one sphere at second order
//! (`stability::single_allowed`), and the sphere rolls on 961 to 912.

mod common;
use common::*;
use packing_core::{CellGrid, Settler};

#[test]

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
