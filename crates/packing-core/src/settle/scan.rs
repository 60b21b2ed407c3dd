//! What a segment's event search reads and fills ([`Scan`]): the
//! candidates a segment could meet, collected from the grid, and the tests
//! of which of them are contacts at the segment's start or kept by it.

use super::path::Contact;
use crate::geometry::{UNIT_RADIUS, UNIT_SIGMA, Vec3};
use crate::grid::CellGrid;
use crate::tolerance::CONTACT_TOL;

/// What a segment's event search reads and fills: the grid, the sphere
/// being moved (`skip`) and its radius, its contacts at the segment's start,
/// the centres of the contacts the segment keeps, and the candidates it
/// collects, each with its radius. `UNIT` says that the moving sphere and
/// every sphere of the grid have the unit diameter: every contact distance
/// is then the constant 1 and the arithmetic is that of unit spheres, with
/// no radius read (the beds of every scene without sizes).
pub(super) struct Scan<'a, const UNIT: bool> {
    pub(super) grid: &'a CellGrid,
    pub(super) skip: u32,
    pub(super) radius: f64,
    pub(super) contacts: &'a [Contact],
    pub(super) kept: &'a [Vec3],
    pub(super) cands: &'a mut Vec<Candidate>,
}

/// Which bands of radii of the grid a query reads (see [`CellGrid`]).
#[derive(Clone, Copy)]
pub(super) enum Bands {
    All,
    Smallest,
    Larger,
}

/// A sphere image a segment could meet: its id, its centre in the frame of
/// the moving sphere, and its radius (as the grid keeps it: the candidate
/// stays 32 bytes; the pair's contact distance is the moving sphere's
/// radius plus this, exact in f64).
pub(super) type Candidate = (u32, Vec3, f32);

impl<const UNIT: bool> Scan<'_, UNIT> {
    /// The reach of the moving sphere towards the smallest band of the grid:
    /// how far from a path a centre of that band can be met.
    #[inline(always)]
    pub(super) fn reach(&self) -> f64 {
        if UNIT {
            UNIT_SIGMA
        } else {
            self.radius + self.grid.base_radius()
        }
    }

    /// The contact distance of the moving sphere and a candidate of radius
    /// `rq`.
    #[inline(always)]
    pub(super) fn sigma(&self, rq: f32) -> f64 {
        if UNIT {
            UNIT_SIGMA
        } else {
            self.radius + rq as f64
        }
    }

    /// The contact distance of the moving sphere and the largest sphere of
    /// the grid.
    #[inline(always)]
    fn widest(&self) -> f64 {
        if UNIT {
            UNIT_SIGMA
        } else {
            self.radius + self.grid.largest_radius()
        }
    }

    /// Appends every sphere image other than the moving one whose cell meets
    /// the box `[lo, hi]` (a larger band's grown, see [`CellGrid`]) and whose
    /// centre is within `extra` plus the pair's contact distance (plus the
    /// contact tolerance) of `c`, horizontally if `column`: the candidates a
    /// segment can meet or end touching. The others cannot be met and cannot
    /// touch the segment's end.
    #[inline(always)]
    pub(super) fn collect(&mut self, c: Vec3, extra: f64, column: bool, lo: Vec3, hi: Vec3) {
        self.collect_at(Bands::All, c, extra, column, lo, hi);
    }

    #[inline(always)]
    pub(super) fn collect_at(
        &mut self,
        bands: Bands,
        c: Vec3,
        extra: f64,
        column: bool,
        lo: Vec3,
        hi: Vec3,
    ) {
        let widest = self.widest();
        let (cands, skip, grid) = (&mut *self.cands, self.skip, self.grid);
        // The filter keeps spheres out to extra + sigma + CONTACT_TOL, sigma
        // the moving sphere's radius plus the largest in the grid (so it
        // keeps a few a smaller sphere's reach would not, which the event
        // solvers reject by their own pair's distance); so must the box, or
        // a sphere touching the path's end from just across a cell boundary
        // (lattice beds put centres exactly on them) would be missed and the
        // next segment start inside it.
        let r = extra + widest + CONTACT_TOL;
        let r2 = r * r;
        let tol = Vec3::repeat(CONTACT_TOL);
        let (lo, hi) = (lo - tol, hi + tol);
        macro_rules! visit {
            ($f:expr) => {
                match bands {
                    Bands::All => grid.for_each_in_box(lo, hi, $f),
                    Bands::Smallest => grid.for_each_in_base_box(lo, hi, $f),
                    Bands::Larger => grid.for_each_in_larger_boxes(lo, hi, $f),
                }
            };
        }
        // Two loops, not one with a test per entry: this is the innermost
        // loop of a deposit.
        if column {
            visit!(|id, q: Vec3, rq| {
                let w = q - c;
                let rq = if UNIT { UNIT_RADIUS as f32 } else { rq as f32 };
                push_if(
                    cands,
                    (id, q, rq),
                    w.x * w.x + w.y * w.y <= r2 && id != skip,
                );
            });
        } else {
            visit!(|id, q: Vec3, rq| {
                let rq = if UNIT { UNIT_RADIUS as f32 } else { rq as f32 };
                push_if(
                    cands,
                    (id, q, rq),
                    (q - c).norm_squared() <= r2 && id != skip,
                );
            });
        }
    }

    /// Whether the image of sphere `id` at `q` touched the moving sphere at
    /// the segment's start.
    #[inline(always)]
    pub(super) fn is_contact(&self, id: u32, q: &Vec3) -> bool {
        self.contacts
            .iter()
            .any(|c| c.id == id && same_image(&c.centre, q))
    }

    /// Whether the image at `q` is a contact the segment keeps.
    #[inline(always)]
    pub(super) fn is_kept(&self, q: &Vec3) -> bool {
        self.kept.iter().any(|c| same_image(q, c))
    }
}

/// Appends `x` to `v` if `keep`, without a branch on `keep`: the kernel's
/// filters pass about half their entries in no predictable pattern, so a
/// branch would be mispredicted about once per entry.
#[inline(always)]
pub(super) fn push_if<T: Copy>(v: &mut Vec<T>, x: T, keep: bool) {
    v.push(x);
    let n = v.len() - usize::from(!keep);
    v.truncate(n);
}

/// The squared distance below which two centres are one image of a sphere:
/// the same stored centre reached by two grid queries, whose periodic shifts
/// may be summed differently (round-off of 1e-15). Not a tolerance of the
/// physics: images of one sphere are 3 contact distances apart and two
/// spheres cannot be closer than the smallest diameter (0.2 at least: the
/// ratio is at most 5) without overlapping, so any threshold between
/// round-off and 0.04 gives the same answer.
const SAME_IMAGE_SQ: f64 = 1e-12;

/// Whether `a` and `b` are the centre of one sphere image (see
/// [`SAME_IMAGE_SQ`]).
#[inline]
fn same_image(a: &Vec3, b: &Vec3) -> bool {
    (a - b).norm_squared() < SAME_IMAGE_SQ
}
