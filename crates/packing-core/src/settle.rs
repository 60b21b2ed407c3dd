//! The settle kernel: move one sphere downhill, everything else held fixed,
//! until it is stable (model.md section 3).
//!
//! The motion is a chain of exact segments, each chosen by
//! [`stability::steepest_descent`] from the contacts at its start:
//!
//! - **free fall** along a vertical line;
//! - **rolling on one sphere** `j`: a meridian of the unit sphere around
//!   `c_j`, down to its equator, where the contact is lost;
//! - **rolling on two spheres** `j, k`: the circle of points at distance 1
//!   from both, towards its lowest point, until one reaction vanishes.
//!
//! A segment ends at its first event: a new contact (a quadratic along a
//! line, a trigonometric equation `A cos + B sin = C` along an arc), the base,
//! or the loss of a contact. Contacts are then found afresh, and the next path
//! is built on the contacts it keeps, so it starts at distance exactly 1 from
//! them and round-off does not accumulate over long chains of rolls; a sphere
//! at rest is put at distance exactly 1 from its three supports.
//!
//! **Degenerate equilibria.** On an apex, on the symmetric saddle of two
//! spheres, on an edge of the support triangle, or on supports whose
//! horizontal projections are collinear, gravity is balanced to first order
//! but a horizontal direction is free ([`stability::horizontal_escapes`]).
//! The sphere rolls off along it. Where several are free, the caller's
//! [`TieBreak`] picks one: a uniformly random angle on an apex, one of the
//! equivalent directions otherwise (the k-th of the list, k drawn uniformly).
//!
//! **Contacts just left.** A sphere that starts a segment touching a contact
//! it does not keep moves away from it (the descent is allowed); roots of the
//! contact equation within [`ANGLE_WINDOW`] of the start belong to that
//! contact and are not events. Along a line a separating contact can never be
//! met again.
//!
//! **Supports.** A sphere at rest on more than three spheres keeps the triple
//! chosen by [`stability::support_triple`] (largest smallest reaction).

use crate::geometry::{CONTACT_RANGE, Vec3, in_contact, on_base};
use crate::grid::CellGrid;
use crate::packing::{Packing, SphereId, Support};
use crate::stability::{self, Face};
use crate::tolerance::{
    ANGLE_WINDOW, CONTACT_TOL, DEGENERATE_PAIR, ESCAPE_TANGENT_TOL, GRAZE_TOL, MAX_SETTLE_EVENTS,
    SINES_ARC,
};
use std::f64::consts::{FRAC_PI_2, TAU};

/// Puts a resting centre at distance exactly 1 from its three supports
/// (Newton steps on the three distance equations; the corrections are at
/// round-off level, so two or three steps reach the fixed point). Rolling
/// segments need no such step: each path is built on its kept contacts, so
/// it starts at distance exactly 1 from them. Only the supports are used,
/// never a contact that is being left, which could pull the centre off them.
///
/// When the supports are nearly coplanar the step amplifies their residuals
/// (contacts are found within [`CONTACT_TOL`]): 4e-11 once became a move of
/// 3e-8, into a fourth contact. A step longer than `CONTACT_TOL` is
/// therefore not taken; the centre stays where the kernel found it, within
/// the tolerance of its supports, and a move that short cannot push it into
/// anything by more than that.
/// Newton's stop in [`project_onto`]: residuals of the distance equations at
/// the round-off of a unit distance (a few ulps of 1), which further steps
/// cannot reduce. A stopping rule of the iteration, not a tolerance of the
/// physics: whether the projection is taken is decided by [`CONTACT_TOL`].
const NEWTON_RESIDUAL: f64 = 1e-15;

fn project_onto(p: &mut Vec3, c: [Vec3; 3]) {
    let start = *p;
    let mut q = *p;
    for _ in 0..4 {
        let w = c.map(|ck| q - ck);
        let d = w.map(|wk| wk.norm());
        let r = nalgebra::Vector3::new(d[0] - 1.0, d[1] - 1.0, d[2] - 1.0);
        if r.amax() < NEWTON_RESIDUAL {
            break;
        }
        let j = nalgebra::Matrix3::from_rows(&[
            (w[0] / d[0]).transpose(),
            (w[1] / d[1]).transpose(),
            (w[2] / d[2]).transpose(),
        ]);
        match j.try_inverse() {
            Some(inv) => q -= inv * r,
            None => break,
        }
    }
    if (q - start).norm() <= CONTACT_TOL {
        *p = q;
    }
}

/// The source of tie-breaking numbers: uniform in `[0, 1)`. The kernel asks
/// only at degenerate equilibria, so it costs nothing in ordinary segments.
pub trait TieBreak {
    /// A number uniform in `[0, 1)`.
    fn uniform(&mut self) -> f64;
}

impl<F: FnMut() -> f64> TieBreak for F {
    fn uniform(&mut self) -> f64 {
        self()
    }
}

/// Why a settle call failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettleError {
    /// No rest within [`MAX_SETTLE_EVENTS`] segments.
    #[error(
        "sphere {sphere} did not come to rest within {events} kernel events; last position {position:?}, contacts {contacts:?}"
    )]
    NoRest {
        /// The sphere being settled.
        sphere: u32,
        /// How many events were taken.
        events: usize,
        /// Its last (unwrapped) position.
        position: [f64; 3],
        /// Its contact set at that moment.
        contacts: Vec<u32>,
    },
    /// A non-finite position (corrupt input).
    #[error("sphere {sphere} has a non-finite position {position:?}")]
    NonFinite {
        /// The sphere being settled.
        sphere: u32,
        /// Its position.
        position: [f64; 3],
    },
}

/// What a settle call did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettleOutcome {
    /// Kernel segments taken (0 when the sphere was already stable).
    pub segments: usize,
    /// Height lost, start minus end.
    pub drop: f64,
    /// Straight-line distance from start to end (unwrapped).
    pub displacement: f64,
    /// What it rests on now.
    pub support: Support,
}

#[derive(Debug, Clone, Copy)]
struct Contact {
    id: u32,
    /// Centre of the touching image, in the frame of the moving sphere.
    c: Vec3,
}

/// The kernel with its scratch buffers; reuse one across calls to avoid
/// allocation in hot loops.
#[derive(Debug, Clone)]
pub struct Settler {
    max_events: usize,
    /// Positions at the end of each segment of the last call, when tracing.
    trace: Option<Vec<Vec3>>,
    contacts: Vec<Contact>,
    normals: Vec<Vec3>,
    /// Sphere images the last segment could meet (id, centre in its frame).
    cands: Vec<(u32, Vec3)>,
    escapes: Vec<Vec3>,
}

/// A segment's path, parametrized by path length `s >= 0`, with the length
/// at which it ends by itself (contact lost, lowest point, base) unless a new
/// contact comes first.
#[derive(Debug, Clone, Copy)]
enum Path {
    /// Vertical fall from `p0`.
    Line { p0: Vec3 },
    /// Meridian of the unit sphere around `c`: `c + sin(theta) h + cos(theta) e_z`,
    /// from the angle whose sine and cosine are `(s0, c0)` to the equator.
    Meridian { c: Vec3, h: Vec3, s0: f64, c0: f64 },
    /// Circle `m + rho (cos(phi) e1 + sin(phi) e2)` with `phi = phi0 + sigma psi`;
    /// `e1` points to its lowest point, `s_ax` is the horizontal part of its axis;
    /// `u0` is `(cos(phi0), sin(phi0))`.
    Circle {
        m: Vec3,
        rho: f64,
        e1: Vec3,
        e2: Vec3,
        phi0: f64,
        u0: (f64, f64),
        sigma: f64,
        s_ax: f64,
        kappa: f64,
    },
}

impl Path {
    /// The path from `p` that keeps the contacts of `face` (centres `ca`,
    /// `cb`), starting along `dir`.
    fn new(p: &Vec3, face: Face, ca: Vec3, cb: Vec3, dir: &Vec3) -> Path {
        match face {
            Face::Free => Path::Line { p0: *p },
            Face::One(_) => {
                let n = (p - ca).normalize();
                let hd = Vec3::new(dir.x, dir.y, 0.0);
                let hn = hd.norm();
                let h = if hn > 0.0 { hd / hn } else { Vec3::x() };
                // The start's angle from the top, in [0, pi/2], as its sine
                // and cosine: the kernel never needs the angle itself.
                let a = n.dot(&h).max(0.0);
                let (s0, c0) = if n.z > 0.0 {
                    // Both are at most 1: no need for hypot's guards.
                    let r = (a * a + n.z * n.z).sqrt();
                    (a / r, n.z / r)
                } else {
                    (1.0, 0.0)
                };
                Path::Meridian { c: ca, h, s0, c0 }
            }
            Face::Two(..) => {
                let dv = cb - ca;
                let dl = dv.norm();
                let ax = dv / dl;
                let m = (ca + cb) * 0.5;
                let rho = (1.0 - 0.25 * dl * dl).max(0.0).sqrt();
                let s_ax = (1.0 - ax.z * ax.z).max(0.0).sqrt();
                let e1 = (Vec3::new(0.0, 0.0, -1.0) + ax * ax.z) / s_ax;
                let e2 = ax.cross(&e1);
                let w0 = p - m;
                let (wc, ws) = (w0.dot(&e1), w0.dot(&e2));
                let phi0 = ws.atan2(wc);
                let wr = (wc * wc + ws * ws).sqrt();
                let u0 = if wr > 0.0 {
                    (wc / wr, ws / wr)
                } else {
                    (1.0, 0.0)
                };
                // The tangent of increasing phi, up to the factor rho > 0,
                // which the sign below does not need.
                let tplus = e2 * wc - e1 * ws;
                let sigma = if dir.dot(&tplus) >= 0.0 { 1.0 } else { -1.0 };
                // One reaction vanishes where cos(phi) = -kappa (see `natural_end`).
                let kappa = 2.0 * ax.z.abs() * rho / (dl * s_ax);
                Path::Circle {
                    m,
                    rho,
                    e1,
                    e2,
                    phi0,
                    u0,
                    sigma,
                    s_ax,
                    kappa,
                }
            }
        }
    }

    /// The length at which the path ends without meeting a new sphere.
    fn natural_end(&self) -> f64 {
        match *self {
            // The base.
            Path::Line { p0 } => p0.z - 0.5,
            // The equator, where the contact is lost (or the base is met).
            Path::Meridian { s0, c0, .. } => c0.atan2(s0),
            Path::Circle {
                m,
                rho,
                phi0,
                sigma,
                s_ax,
                kappa,
                ..
            } => {
                // Angle travelled to the lowest point (phi = 0).
                let psi_low = rem_tau(-sigma * phi0);
                let mut best = psi_low;
                // The reaction of the higher contact vanishes at
                // cos(phi) = -kappa, kappa = 2 |a_z| rho / (|D| s_ax), where
                // the sphere starts to roll on the lower one alone.
                if kappa < 1.0 {
                    best = best.min((psi_low - (-kappa).acos()).max(0.0));
                }
                // The base: m_z - rho s_ax cos(phi) = 1/2.
                let cos_base = (m.z - 0.5) / (rho * s_ax);
                if cos_base <= 1.0 {
                    let hit = psi_low - cos_base.max(-1.0).acos();
                    if hit >= 0.0 {
                        best = best.min(hit);
                    }
                }
                best * rho
            }
        }
    }

    fn at(&self, s: f64) -> Vec3 {
        match *self {
            Path::Line { p0 } => Vec3::new(p0.x, p0.y, p0.z - s),
            Path::Meridian { c, h, s0, c0 } => {
                let (ss, cs) = s.sin_cos();
                let (sn, cn) = (s0 * cs + c0 * ss, c0 * cs - s0 * ss);
                if cn <= 0.0 || s >= FRAC_PI_2 {
                    // The equator exactly, so the contact just left is level.
                    Vec3::new(c.x + h.x, c.y + h.y, c.z)
                } else {
                    c + h * sn + Vec3::z() * cn
                }
            }
            Path::Circle {
                m,
                rho,
                e1,
                e2,
                phi0,
                sigma,
                ..
            } => {
                let phi = phi0 + sigma * s / rho;
                let (sn, cs) = phi.sin_cos();
                m + (e1 * cs + e2 * sn) * rho
            }
        }
    }
}

/// Appends to `cands` every sphere image other than `skip` whose cell meets
/// the box `[lo, hi]` and whose centre is within `r` (plus the contact
/// tolerance) of `c`, horizontally if `column`: the candidates a segment can
/// meet or end touching.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn collect_candidates(
    grid: &CellGrid,
    skip: u32,
    c: Vec3,
    r: f64,
    column: bool,
    lo: Vec3,
    hi: Vec3,
    cands: &mut Vec<(u32, Vec3)>,
) {
    let r2 = (r + CONTACT_TOL) * (r + CONTACT_TOL);
    // The filter keeps spheres out to r + CONTACT_TOL; so must the box, or a
    // sphere touching the path's end from just across a cell boundary
    // (lattice beds put centres exactly on them) would be missed and the
    // next segment start inside it.
    let tol = Vec3::repeat(CONTACT_TOL);
    let (lo, hi) = (lo - tol, hi + tol);
    // Two loops, not one with a test per entry: this is the innermost loop
    // of a deposit.
    if column {
        grid.for_each_in_box(lo, hi, move |id, q| {
            let w = q - c;
            push_if(cands, (id, q), w.x * w.x + w.y * w.y <= r2 && id != skip);
        });
    } else {
        grid.for_each_in_box(lo, hi, move |id, q| {
            push_if(cands, (id, q), (q - c).norm_squared() <= r2 && id != skip);
        });
    }
}

/// Appends `x` to `v` if `keep`, without a branch on `keep`: the kernel's
/// filters pass about half their entries in no predictable pattern, so a
/// branch would be mispredicted about once per entry.
#[inline(always)]
fn push_if<T: Copy>(v: &mut Vec<T>, x: T, keep: bool) {
    v.push(x);
    let n = v.len() - usize::from(!keep);
    v.truncate(n);
}

/// The length of the probe along each way out of a degenerate equilibrium
/// in [`Settler::escape_face`]. A probe length, not a tolerance: it only
/// ranks the ways out by their second-order drops (of order its square,
/// 1e-8, far above round-off); the segment then taken finds its events
/// exactly.
const ESCAPE_PROBE: f64 = 1e-4;

/// The squared distance below which two centres are one image of a sphere:
/// the same stored centre reached by two grid queries, whose periodic shifts
/// may be summed differently (round-off of 1e-15). Not a tolerance of the
/// physics: images of one sphere are L >= 3 apart and two spheres cannot be
/// closer than 1 without overlapping, so any threshold between round-off
/// and 1 gives the same answer.
const SAME_IMAGE_SQ: f64 = 1e-12;

/// Whether `a` and `b` are the centre of one sphere image (see
/// [`SAME_IMAGE_SQ`]).
#[inline]
fn same_image(a: &Vec3, b: &Vec3) -> bool {
    (a - b).norm_squared() < SAME_IMAGE_SQ
}

/// `x.rem_euclid(TAU)`, to the bit, without the library's `fmod` for the
/// usual `|x| < TAU` (where `x % TAU` is `x` itself).
#[inline]
fn rem_tau(x: f64) -> f64 {
    if x.abs() < TAU {
        if x < 0.0 { x + TAU } else { x }
    } else {
        x.rem_euclid(TAU)
    }
}

/// The first angle `x >= x0` congruent to `x_root` modulo 2 pi. For a contact
/// touching at the start, roots within [`ANGLE_WINDOW`] of `x0` are its own
/// (it is being left) and are skipped; for any other sphere a root that
/// round-off put just before `x0` counts as `x0`.
#[inline]
fn first_root(x_root: f64, x0: f64, in_contact: bool) -> f64 {
    let d = rem_tau(x_root - x0);
    if in_contact {
        if !(ANGLE_WINDOW..=TAU - ANGLE_WINDOW).contains(&d) {
            f64::INFINITY
        } else {
            x0 + d
        }
    } else if d > TAU - ANGLE_WINDOW {
        x0
    } else {
        x0 + d
    }
}

impl Default for Settler {
    fn default() -> Self {
        Self::new()
    }
}

impl Settler {
    /// A kernel with empty scratch buffers and the event bound
    /// [`MAX_SETTLE_EVENTS`].
    pub fn new() -> Self {
        Self {
            max_events: MAX_SETTLE_EVENTS,
            trace: None,
            contacts: Vec::new(),
            normals: Vec::new(),
            cands: Vec::new(),
            escapes: Vec::new(),
        }
    }

    /// The same kernel with another bound on events per call.
    pub fn with_max_events(mut self, max_events: usize) -> Self {
        self.max_events = max_events;
        self
    }

    /// The same kernel, recording the position after every segment.
    pub fn with_trace(mut self) -> Self {
        self.trace = Some(Vec::new());
        self
    }

    /// Positions (in the frame of the start, unwrapped) at the end of each
    /// segment of the last call; empty unless built [`Settler::with_trace`].
    pub fn trace(&self) -> &[Vec3] {
        self.trace.as_deref().unwrap_or(&[])
    }

    /// Settles sphere `i` of `packing` against all the others where they are,
    /// updating its position, image counters, support and its grid entry.
    /// The grid must hold every other sphere of the packing at its current
    /// place; sphere `i` itself may be absent (it is put at its final place).
    pub fn settle(
        &mut self,
        packing: &mut Packing,
        grid: &mut CellGrid,
        i: usize,
        tie: &mut impl TieBreak,
    ) -> Result<SettleOutcome, SettleError> {
        let start = packing.pos[i];
        if !(start.x.is_finite() && start.y.is_finite() && start.z.is_finite()) {
            return Err(SettleError::NonFinite {
                sphere: i as u32,
                position: start.into(),
            });
        }
        let mut p = start;
        let mut segments = 0;
        if let Some(t) = &mut self.trace {
            t.clear();
        }
        let support = loop {
            if segments == 0 {
                // A sphere above every column near it (a new drop) has no
                // contacts; the column tops say so without a grid scan.
                if p.z > grid.top_near(p.x, p.y, 1.0) + 1.0 + CONTACT_TOL {
                    self.contacts.clear();
                } else {
                    self.gather_contacts(grid, i, &p);
                }
            } else {
                self.contacts_from_candidates(&p);
            }
            if on_base(p.z) {
                p.z = p.z.max(0.5);
                break Support::Base;
            }
            self.normals.clear();
            self.normals
                .extend(self.contacts.iter().map(|c| (p - c.c).normalize()));
            if stability::clearly_stable_triple(&self.normals) {
                // What the general test below concludes for these three
                // normals, without its search (see the function's proof).
                let mut ids = [0, 1, 2].map(|k| SphereId(self.contacts[k].id));
                ids.sort();
                project_onto(&mut p, [0, 1, 2].map(|k| self.contacts[k].c));
                break Support::Spheres(ids);
            }
            let (face, dir) = match stability::steepest_descent(&self.normals) {
                Some(d) => (d.face, d.dir),
                None => {
                    stability::horizontal_escapes_into(&self.normals, &mut self.escapes);
                    let escapes = &self.escapes;
                    if escapes.is_empty() {
                        let t = stability::support_triple(&self.normals)
                            .expect("a strictly stable sphere has a support triple");
                        let mut ids = t.map(|k| SphereId(self.contacts[k].id));
                        ids.sort();
                        project_onto(&mut p, t.map(|k| self.contacts[k].c));
                        break Support::Spheres(ids);
                    }
                    let e = if escapes.len() == 1 && escapes[0] == Vec3::zeros() {
                        let a = TAU * tie.uniform();
                        Vec3::new(a.cos(), a.sin(), 0.0)
                    } else if escapes.len() == 1 {
                        escapes[0]
                    } else {
                        let k = ((tie.uniform() * escapes.len() as f64) as usize)
                            .min(escapes.len() - 1);
                        escapes[k]
                    };
                    (self.escape_face(&p, &e), e)
                }
            };
            segments += 1;
            if segments > self.max_events {
                let l = packing.bbox.length();
                let q = p + Vec3::new(
                    l * packing.image[i][0] as f64,
                    l * packing.image[i][1] as f64,
                    0.0,
                );
                return Err(SettleError::NoRest {
                    sphere: i as u32,
                    events: segments - 1,
                    position: q.into(),
                    contacts: self.contacts.iter().map(|c| c.id).collect(),
                });
            }
            p = self.segment(grid, i, &p, face, &dir);
            if let Some(t) = &mut self.trace {
                t.push(p);
            }
        };
        let moved = p - start;
        packing.set_position(i, p);
        packing.support[i] = support;
        grid.update(i as u32, &packing.pos[i]);
        Ok(SettleOutcome {
            segments,
            drop: start.z - p.z,
            displacement: moved.norm(),
            support,
        })
    }

    /// The contacts at the end of a segment, from the images it scanned.
    fn contacts_from_candidates(&mut self, p: &Vec3) {
        self.contacts.clear();
        for &(id, c) in &self.cands {
            push_if(
                &mut self.contacts,
                Contact { id, c },
                in_contact((c - p).norm_squared()),
            );
        }
    }

    /// All spheres (images) within contact tolerance of `p`, except `i`.
    fn gather_contacts(&mut self, grid: &CellGrid, i: usize, p: &Vec3) {
        self.contacts.clear();
        let contacts = &mut self.contacts;
        grid.for_each_contact(*p, i as u32, |id, c, _| {
            contacts.push(Contact { id, c });
        });
    }

    /// The face along which a degenerate equilibrium is left in the
    /// horizontal direction `e`. Candidates keep contacts tangent to `e`: one
    /// contact directly below (an apex) or a pair. Each is followed for a
    /// short probe length; the one that drops furthest without entering any
    /// other contact is taken (the second-order steepest descent). This
    /// decides, for example, that a sphere on three supports in one vertical
    /// plane rolls over the middle one and leaves the outer two.
    fn escape_face(&self, p: &Vec3, e: &Vec3) -> Face {
        let tangent: Vec<usize> = (0..self.normals.len())
            .filter(|&k| self.normals[k].dot(e).abs() <= ESCAPE_TANGENT_TOL)
            .collect();
        let mut faces: Vec<Face> = Vec::new();
        for (x, &a) in tangent.iter().enumerate() {
            if self.normals[a].xy().norm() <= ESCAPE_TANGENT_TOL {
                faces.push(Face::One(a));
            }
            for &b in &tangent[x + 1..] {
                if self.normals[a].cross(&self.normals[b]).norm() > DEGENERATE_PAIR {
                    faces.push(Face::Two(a, b));
                }
            }
        }
        let mut best: Option<(Face, f64)> = None;
        for &face in &faces {
            let (ca, cb) = self.face_centres(face);
            let q = Path::new(p, face, ca, cb, e).at(ESCAPE_PROBE);
            let clear = self
                .contacts
                .iter()
                .all(|c| (q - c.c).norm() >= 1.0 - GRAZE_TOL);
            let drop = p.z - q.z;
            if clear && best.is_none_or(|(_, d)| drop > d) {
                best = Some((face, drop));
            }
        }
        best.map(|(f, _)| f)
            .or(faces.first().copied())
            .unwrap_or(Face::Free)
    }

    /// The centres of the contacts a face keeps.
    fn face_centres(&self, face: Face) -> (Vec3, Vec3) {
        match face {
            Face::Free => (Vec3::zeros(), Vec3::zeros()),
            Face::One(a) => (self.contacts[a].c, self.contacts[a].c),
            Face::Two(a, b) => (self.contacts[a].c, self.contacts[b].c),
        }
    }

    /// Runs one segment from `p` along `face` in direction `dir` and returns
    /// the position at its first event. Every sphere image the segment could
    /// meet is left in `self.cands`, which therefore also holds every contact
    /// at the returned position.
    fn segment(&mut self, grid: &CellGrid, i: usize, p: &Vec3, face: Face, dir: &Vec3) -> Vec3 {
        let mut cands = std::mem::take(&mut self.cands);
        cands.clear();
        // Candidates are kept only within `r` of `c` (a ball around the arc
        // travelled, or a vertical cylinder when `column`): the others cannot
        // be met and cannot touch the segment's end.
        let collect =
            |c: Vec3, r: f64, column: bool, lo: Vec3, hi: Vec3, cands: &mut Vec<(u32, Vec3)>| {
                collect_candidates(grid, i as u32, c, r, column, lo, hi, cands)
            };
        let contacts = &self.contacts;
        let is_contact =
            |id: u32, q: &Vec3| contacts.iter().any(|c| c.id == id && same_image(&c.c, q));
        let (ca, cb) = self.face_centres(face);
        let kept = |q: &Vec3| match face {
            Face::Free => false,
            Face::One(_) => same_image(q, &ca),
            Face::Two(..) => same_image(q, &ca) || same_image(q, &cb),
        };
        let path = Path::new(p, face, ca, cb, dir);
        let end = match path {
            Path::Line { .. } => {
                let mut best = path.natural_end();
                // Search downward in slabs, from the highest centre that can be
                // met (none above the start, none above the local column tops);
                // stop once nothing lower can be met first.
                let mut top = p.z.min(grid.top_near(p.x, p.y, 1.0));
                let mut scanned = 0;
                let layer = grid.layer_height();
                loop {
                    // Whole layers of cells, from the one holding top - 2 up;
                    // the box's ends lie inside layers, so the next slab starts
                    // at the layer below and no layer is read twice (its
                    // spheres would be candidates, and contacts, twice).
                    let floor = grid.layer_floor(top - 2.0);
                    collect(
                        *p,
                        1.0,
                        true,
                        Vec3::new(p.x - 1.0, p.y - 1.0, floor + 0.5 * layer),
                        Vec3::new(p.x + 1.0, p.y + 1.0, top),
                        &mut cands,
                    );
                    for (id, q) in &cands[scanned..] {
                        let w = p - q;
                        let h2 = w.x * w.x + w.y * w.y;
                        if h2 >= 1.0 || w.z < 0.0 || is_contact(*id, q) {
                            continue;
                        }
                        let t1 = (w.z - (1.0 - h2).sqrt()).max(0.0);
                        best = best.min(t1);
                    }
                    scanned = cands.len();
                    // Done once nothing lower can be met first, or the lowest
                    // layer (which holds everything below it) has been read.
                    if floor < p.z - best - 1.0 || floor <= 0.0 {
                        break;
                    }
                    top = floor - 0.5 * layer;
                }
                path.at(best)
            }
            Path::Meridian { c, h, s0, c0 } => {
                // The arc c + sin(t) h + cos(t) e_z, t from theta0 to pi/2,
                // lies in the box spanned by its ends' coordinates (sin t
                // runs over [s0, 1], cos t over [0, c0]), and, being at most
                // a half turn, within half its chord of the chord's midpoint.
                // A sphere it can meet lies within 1 of both.
                let (xa, xb) = (c.x + h.x * s0, c.x + h.x);
                let (ya, yb) = (c.y + h.y * s0, c.y + h.y);
                let end = Vec3::new(xb, yb, c.z);
                let reach = CONTACT_RANGE;
                collect(
                    (p + end) * 0.5,
                    0.5 * (end - p).norm() + 1.0,
                    false,
                    Vec3::new(xa.min(xb) - reach, ya.min(yb) - reach, c.z - reach),
                    Vec3::new(xa.max(xb) + reach, ya.max(yb) + reach, c.z + c0 + reach),
                    &mut cands,
                );
                // The first event, as the sine and cosine of its angle t on
                // the meridian: the equator, where the contact is lost, unless
                // a root comes first. Roots are found and compared as sines
                // and cosines (the arc is less than a quarter turn, so two
                // signs of sines place a root inside it): no trigonometry.
                let (mut sb, mut cb) = (1.0, 0.0);
                for &(id, q) in &cands {
                    let d = q - c;
                    let dd = d.norm_squared();
                    if dd >= 4.0 || kept(&q) {
                        continue;
                    }
                    // Contact where u . D = |D|^2 / 2, u = sin(t) h + cos(t) e_z,
                    // i.e. where A sin t + B cos t = k.
                    let (aa, bb) = (h.dot(&d), d.z);
                    let k = 0.5 * dd;
                    // Cheap rejection: the largest value of A sin t + B cos t on
                    // the arc still searched is at an end unless the peak
                    // t = atan2(A, B) lies inside, after the start and before
                    // the end.
                    let peak_inside = aa * c0 - bb * s0 >= 0.0 && bb * sb - aa * cb >= 0.0;
                    if !peak_inside && aa * s0 + bb * c0 < k && aa * sb + bb * cb < k {
                        continue;
                    }
                    let r2 = aa * aa + bb * bb;
                    if k * k > r2 {
                        continue;
                    }
                    // f = |D|^2 - 2 R cos(t - alpha) decreases through the
                    // root t = alpha - beta, alpha = atan2(A, B), cos(beta) = k / R.
                    let rr = r2.sqrt();
                    let (sa, ca) = (aa / rr, bb / rr);
                    let cbeta = (k / rr).min(1.0);
                    let sbeta = ((1.0 - cbeta) * (1.0 + cbeta)).max(0.0).sqrt();
                    let (st, ct) = (sa * cbeta - ca * sbeta, ca * cbeta + sa * sbeta);
                    // The root's angle after the start, delta = t - theta0.
                    let sd = st * c0 - ct * s0;
                    let cd = ct * c0 + st * s0;
                    if cd > 0.0 && sd.abs() < ANGLE_WINDOW {
                        if is_contact(id, &q) {
                            // A contact touching at the start: this root is
                            // its own, and it is being left.
                            continue;
                        }
                        if sd <= 0.0 {
                            // Round-off put the root just before the start:
                            // the sphere is met at once.
                            (sb, cb) = (s0, c0);
                            continue;
                        }
                    }
                    // After the start and before the event so far.
                    if sd > 0.0 && sb * ct - cb * st > 0.0 {
                        (sb, cb) = (st, ct);
                    }
                }
                c + h * sb + Vec3::z() * cb
            }
            Path::Circle {
                m,
                rho,
                e1,
                e2,
                phi0,
                u0: (u0c, u0s),
                sigma,
                s_ax,
                ..
            } => {
                let best = path.natural_end();
                let r1 = rho + 1.0;
                let mut best_psi = best / rho;
                // The arc's ends in the (e1, e2) plane: for a cheap rejection
                // of candidates, and the far end for the query.
                let (mut u1s, mut u1c) = (phi0 + sigma * best_psi).sin_cos();
                let mut short_arc = best_psi <= std::f64::consts::PI;
                // Whether roots are compared by sines (below), and whether a
                // sphere is met before the natural end.
                let mut sines = best_psi <= SINES_ARC;
                let mut met = false;
                if short_arc {
                    // The arc travelled, at most a half turn in practice,
                    // lies within half its chord of the chord's midpoint, and
                    // the whole circle within rho sqrt(e1_k^2 + e2_k^2) of m
                    // along each axis; only spheres within 1 of both can be met.
                    let end = m + (e1 * u1c + e2 * u1s) * rho;
                    let mid = (p + end) * 0.5;
                    let r = 0.5 * (end - p).norm() + 1.0;
                    let reach = CONTACT_RANGE;
                    let half = |k: usize| rho * (e1[k] * e1[k] + e2[k] * e2[k]).sqrt() + reach;
                    let (hx, hy, hz) = (half(0), half(1), half(2));
                    collect(
                        mid,
                        r,
                        false,
                        Vec3::new(
                            (mid.x - r).max(m.x - hx),
                            (mid.y - r).max(m.y - hy),
                            (mid.z - r).max(m.z - hz),
                        ),
                        Vec3::new(
                            (mid.x + r).min(m.x + hx),
                            (mid.y + r).min(m.y + hy),
                            (mid.z + r).min(m.z + hz),
                        ),
                        &mut cands,
                    );
                } else {
                    let (lo, hi) = (
                        Vec3::new(m.x - r1, m.y - r1, m.z - rho * s_ax - 1.0),
                        Vec3::new(m.x + r1, m.y + r1, p.z + 1.0),
                    );
                    collect(m, r1, false, lo, hi, &mut cands);
                }
                for &(id, q) in &cands {
                    if kept(&q) {
                        continue;
                    }
                    let e = q - m;
                    let ee = e.norm_squared();
                    if ee >= r1 * r1 {
                        continue;
                    }
                    // Contact where A cos(phi) + B sin(phi) = k.
                    let (aa, bb) = (e1.dot(&e), e2.dot(&e));
                    let r2 = aa * aa + bb * bb;
                    let k = (ee + rho * rho - 1.0) / (2.0 * rho);
                    if (k > 0.0 && k * k > r2) || r2 <= 0.0 {
                        continue;
                    }
                    // Cheap rejection: on an arc shorter than a half turn the
                    // largest value of A cos + B sin is at an end unless the
                    // peak direction (A, B) lies between the ends. The far end
                    // moves back to each earlier root found, so spheres that
                    // cannot be reached before the best event so far are
                    // skipped without trigonometry.
                    if short_arc {
                        let peak_inside = sigma * (u0c * bb - u0s * aa) >= 0.0
                            && sigma * (aa * u1s - bb * u1c) >= 0.0;
                        if !peak_inside && aa * u0c + bb * u0s < k && aa * u1c + bb * u1s < k {
                            continue;
                        }
                    }
                    // f decreases (in psi) through phi_e = beta - sigma gamma,
                    // beta = atan2(B, A), cos(gamma) = k / R; its cosine and
                    // sine come from those ratios.
                    let rr = r2.sqrt();
                    let (cbt, sbt) = (aa / rr, bb / rr);
                    let cg = (k / rr).clamp(-1.0, 1.0);
                    let sg = sigma * ((1.0 - cg) * (1.0 + cg)).max(0.0).sqrt();
                    let (ce, se) = (cbt * cg + sbt * sg, sbt * cg - cbt * sg);
                    if sines {
                        // The root's angle after the start, psi = sigma (phi_e - phi0),
                        // as a sine and a cosine; on an arc of less than a
                        // half turn two signs of sines place it inside.
                        let cd = ce * u0c + se * u0s;
                        let sd = sigma * (se * u0c - ce * u0s);
                        if cd > 0.0 && sd.abs() < ANGLE_WINDOW {
                            if is_contact(id, &q) {
                                // Its own root: a contact being left.
                                continue;
                            }
                            if sd <= 0.0 {
                                // Round-off put the root just before the
                                // start: the sphere is met at once.
                                (u1c, u1s, met) = (u0c, u0s, true);
                                continue;
                            }
                        }
                        if sd > 0.0 && sigma * (u1s * ce - u1c * se) > 0.0 {
                            (u1c, u1s, met) = (ce, se, true);
                        }
                    } else {
                        // A longer arc (rare): compare angles.
                        let phi_e = se.atan2(ce);
                        let psi = first_root(sigma * phi_e, sigma * phi0, is_contact(id, &q))
                            - sigma * phi0;
                        if psi < best_psi {
                            best_psi = psi;
                            (u1c, u1s) = if psi == 0.0 { (u0c, u0s) } else { (ce, se) };
                            met = true;
                            short_arc = best_psi <= std::f64::consts::PI;
                            sines = best_psi <= SINES_ARC;
                        }
                    }
                }
                if met {
                    m + (e1 * u1c + e2 * u1s) * rho
                } else {
                    path.at(best_psi * rho)
                }
            }
        };
        self.cands = cands;
        end
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shortcut gives the library's answer to the bit, on the edges
    /// (signed zeros, +-TAU and their neighbours, tiny negatives) and on a
    /// sweep over several turns.
    #[test]
    fn rem_tau_is_rem_euclid() {
        let mut xs = vec![
            0.0,
            -0.0,
            TAU,
            -TAU,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            -1e-300,
            1e300,
            -1e300,
        ];
        for k in [-2.0, -1.0, 1.0, 2.0] {
            let x: f64 = k * TAU;
            xs.extend([x.next_up(), x.next_down()]);
        }
        xs.extend((-40_000..40_000).map(|i| i as f64 * 7.3e-4 + 1e-9));
        for x in xs {
            assert_eq!(
                rem_tau(x).to_bits(),
                x.rem_euclid(TAU).to_bits(),
                "x = {x:e}"
            );
        }
    }
}

#[cfg(test)]
mod projection_tests {
    use super::*;

    /// A well-conditioned tripod: the centre is put at distance 1 from all
    /// three to round-off. A nearly flat one (normals coplanar to 1e-4) with
    /// residuals of 4e-11: the Newton step would be some 1e-7 long and is not
    /// taken, so the centre moves by no more than the contact tolerance.
    #[test]
    fn projection_is_exact_on_a_tripod_and_bounded_on_a_flat_one() {
        let s = (8.0f64 / 9.0).sqrt();
        let tri = [
            Vec3::new(s, 0.0, 1.0 / 3.0),
            Vec3::new(-s / 2.0, s * 3f64.sqrt() / 2.0, 1.0 / 3.0),
            Vec3::new(-s / 2.0, -s * 3f64.sqrt() / 2.0, 1.0 / 3.0),
        ];
        let mut p = Vec3::new(3e-11, -2e-11, 1e-11);
        let c = tri.map(|n| Vec3::zeros() - n);
        project_onto(&mut p, c);
        for ck in c {
            assert!(((p - ck).norm() - 1.0).abs() < 1e-15);
        }
        // Normals in the plane z = 0.99 x to within 1e-4, residuals 4e-11.
        let flat = [
            Vec3::new(0.5, 0.0, 0.495).normalize(),
            Vec3::new(-0.5, 0.5, -0.495 + 1e-4).normalize(),
            Vec3::new(-0.5, -0.5, -0.495).normalize(),
        ];
        let c = [
            Vec3::zeros() - flat[0] * (1.0 + 4e-11),
            Vec3::zeros() - flat[1],
            Vec3::zeros() - flat[2] * (1.0 - 4e-11),
        ];
        let mut p = Vec3::zeros();
        project_onto(&mut p, c);
        assert!(p.norm() <= CONTACT_TOL, "moved by {}", p.norm());
    }
}
