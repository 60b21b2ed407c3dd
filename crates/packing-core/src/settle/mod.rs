//! The settle kernel: move one sphere downhill, everything else held fixed,
//! until it is stable (docs/model.md section 3).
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
//! contact equation within [`crate::tolerance::ANGLE_WINDOW`] of the start belong to that
//! contact and are not events. Along a line a separating contact can never be
//! met again.
//!
//! **Supports.** A sphere at rest on more than three spheres keeps the triple
//! chosen by [`stability::support_triple`] (largest smallest reaction).
//!
//! **Walls.** In a container a wall is a contact with a plane: a slide
//! down a wall or along the edge of two (`Line`, or a `Fall` where they are
//! vertical), a roll on a sphere and a wall (`Circle::about_wall`), and a
//! rest on any three contacts among spheres, walls and the base.
//!
//! **Layout.** This module holds the settle loop (contacts, descent,
//! escapes, rest); `path` the kinds of segment (`Fall`, `Line`, `Meridian`,
//! `Circle`), `events` the event solver of each against spheres, `walls`
//! where each meets a wall, `scan` the candidates a segment collects from
//! the grid, and `rest` the projection of a resting centre onto its
//! supports.

use crate::container::{Wall, touches_wall};
use crate::geometry::{UNIT_RADIUS, UNIT_SIGMA, Vec3, in_contact, on_base};
use crate::grid::CellGrid;
use crate::packing::{Packing, SphereId, Support, WalledSupport};
use crate::stability::{self, Face};
use crate::tolerance::{
    CONTACT_TOL, DEGENERATE_PAIR, ESCAPE_TANGENT_TOL, GRAZE_TOL, MAX_SETTLE_EVENTS, MOVE_TOL,
    RESCUE_AFTER,
};
use path::{Contact, Path, WallContact};
use rest::{Constraint, project_onto, project_onto_mixed};
use scan::{Scan, push_if};
use std::f64::consts::TAU;

mod events;
mod path;
mod rest;
mod scan;
mod walls;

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

/// The kernel with its scratch buffers; reuse one across calls to avoid
/// allocation in hot loops.
#[derive(Debug, Clone)]
pub struct Settler {
    max_events: usize,
    /// Positions at the end of each segment of the last call, when tracing.
    trace: Option<Vec<Vec3>>,
    contacts: Vec<Contact>,
    /// The walls touching the moving sphere; their normals follow the
    /// spheres' in `normals`, so a face index `k >= contacts.len()` is the
    /// wall `walls[k - contacts.len()]`.
    walls: Vec<WallContact>,
    normals: Vec<Vec3>,
    /// Sphere images the last segment could meet (id, centre in its frame).
    cands: Vec<scan::Candidate>,
    escapes: Vec<Vec3>,
    /// Whether a resting centre's projection onto its supports is refused
    /// when it would bring it closer to another contact it overlaps (see
    /// [`Settler::guard_projection`]).
    guard_projection: bool,
}

/// The length of the probe along each way out of a degenerate equilibrium
/// in [`Settler::escape_face`]. A probe length, not a tolerance: it only
/// ranks the ways out by their second-order drops (of order its square,
/// 1e-8, far above round-off); the segment then taken finds its events
/// exactly.
const ESCAPE_PROBE: f64 = 1e-4;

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
            guard_projection: false,
            trace: None,
            contacts: Vec::new(),
            walls: Vec::new(),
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

    /// Whether a resting centre's projection onto its supports is refused
    /// when it would bring the centre closer to another contact it overlaps,
    /// or into one. Each projection moves a centre by at most `CONTACT_TOL`;
    /// a sphere settled again and again (about ten times a cycle under the
    /// passes reading of the stabilization) walks into a neighbour by the
    /// sum of those steps: an overlap of 1.05e-9, past `OVERLAP_TOL`, at
    /// cycle 116 of the no-Monte-Carlo scene. Off by default, which keeps
    /// the bits of every run made before it existed; the passes reading
    /// turns it on.
    pub fn guard_projection(&mut self, on: bool) {
        self.guard_projection = on;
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
        // Unit spheres among unit spheres (every scene without sizes) take
        // the arithmetic of unit spheres, with the constant contact distance
        // 1 and no radius read: the same bits, at the cost before sizes.
        if packing.radius[i] == UNIT_RADIUS && grid.all_unit() {
            self.settle_as::<true>(packing, grid, i, tie)
        } else {
            self.settle_as::<false>(packing, grid, i, tie)
        }
    }

    fn settle_as<const UNIT: bool>(
        &mut self,
        packing: &mut Packing,
        grid: &mut CellGrid,
        i: usize,
        tie: &mut impl TieBreak,
    ) -> Result<SettleOutcome, SettleError> {
        let start = packing.pos[i];
        let radius = packing.radius[i];
        if !(start.x.is_finite() && start.y.is_finite() && start.z.is_finite()) {
            return Err(SettleError::NonFinite {
                sphere: i as u32,
                position: start.into(),
            });
        }
        // The container's walls (none in a periodic bed, where every wall
        // step below does nothing).
        let all_walls: &[Wall] = packing.container.walls();
        let mut p = start;
        let mut segments = 0;
        // Faces whose path made no progress from the current position.
        let mut stalled: Vec<stability::Face> = Vec::new();
        if let Some(t) = &mut self.trace {
            t.clear();
        }
        let support = loop {
            if segments == 0 {
                // A sphere above every column near it (a new drop) has no
                // contacts; the column tops say so without a grid scan.
                if p.z > grid.clear_height(p.x, p.y, radius) + CONTACT_TOL {
                    self.contacts.clear();
                } else {
                    self.gather_contacts(grid, i, radius, &p);
                }
            } else {
                self.contacts_from_candidates::<UNIT>(radius, &p);
            }
            self.touch_walls(all_walls, radius, &p);
            if on_base(p.z, radius) {
                p.z = p.z.max(radius);
                break Support::Base;
            }
            self.normals.clear();
            self.normals
                .extend(self.contacts.iter().map(|c| (p - c.centre).normalize()));
            self.normals
                .extend(self.walls.iter().map(|w| w.wall.normal));
            if stability::clearly_stable_triple(&self.normals) {
                // What the general test below concludes for these three
                // normals, without its search (see the function's proof).
                self.project_resting(&mut p, [0, 1, 2], radius);
                break self.support_of([0, 1, 2]);
            }
            let descent = if stalled.is_empty() {
                stability::steepest_descent(&self.normals)
            } else {
                stability::physical_descent(&self.normals, self.contacts.len(), &stalled)
            };
            let (face, dir) = match descent {
                Some(d) => (d.face, d.dir),
                None => {
                    stability::horizontal_escapes_into(&self.normals, &mut self.escapes);
                    let escapes = &self.escapes;
                    if escapes.is_empty() {
                        let t = stability::support_triple(&self.normals)
                            .expect("a strictly stable sphere has a support triple");
                        self.project_resting(&mut p, t, radius);
                        break self.support_of(t);
                    }
                    let e = pick_escape(escapes, tie);
                    (self.escape_face(&p, radius, &e, all_walls), e)
                }
            };
            segments += 1;
            if segments > self.max_events {
                return Err(self.no_rest(packing, i, &p, segments - 1));
            }
            let next = self.segment::<UNIT>(grid, i, radius, &p, face, &dir, all_walls);
            // A sphere still moving after RESCUE_AFTER events is caught at
            // the boundary between two faces, where the choice of a face and
            // the end of its path disagree by round-off: a path ends where
            // it starts (or a few ulps away, and the next one comes back),
            // and the same face is chosen again. From then on a face whose
            // path moves the sphere by less than MOVE_TOL is excluded until the
            // sphere gets somewhere; the next best way down is taken. Below
            // RESCUE_AFTER nothing changes, so no settle that came to rest
            // before this rescue existed comes to rest elsewhere now.
            if segments > RESCUE_AFTER {
                if (next - p).norm() <= MOVE_TOL {
                    if !stalled.contains(&face) {
                        stalled.push(face);
                    }
                } else {
                    stalled.clear();
                }
            }
            p = next;
            if let Some(t) = &mut self.trace {
                t.push(p);
            }
        };
        let moved = p - start;
        packing.set_position(i, p);
        packing.support[i] = support;
        grid.put(i as u32, &packing.pos[i], radius as f32);
        Ok(SettleOutcome {
            segments,
            drop: start.z - p.z,
            displacement: moved.norm(),
            support,
        })
    }

    /// The error of sphere `i` still moving at `p` (wrapped) after `events`
    /// events: where it is, unwrapped, and what it touches.
    fn no_rest(&self, packing: &Packing, i: usize, p: &Vec3, events: usize) -> SettleError {
        let l = packing.bbox.length();
        let q = p + Vec3::new(
            l * packing.image[i][0] as f64,
            l * packing.image[i][1] as f64,
            0.0,
        );
        SettleError::NoRest {
            sphere: i as u32,
            events,
            position: q.into(),
            contacts: self.contacts.iter().map(|c| c.id).collect(),
        }
    }

    /// The contacts at the end of a segment, from the images it scanned.
    fn contacts_from_candidates<const UNIT: bool>(&mut self, radius: f64, p: &Vec3) {
        self.contacts.clear();
        for &(id, centre, rq) in &self.cands {
            let sigma = if UNIT { UNIT_SIGMA } else { radius + rq as f64 };
            push_if(
                &mut self.contacts,
                Contact { id, centre, sigma },
                in_contact((centre - p).norm_squared(), sigma),
            );
        }
    }

    /// The walls of `all` a sphere of radius `radius` at `p` touches.
    #[inline]
    fn touch_walls(&mut self, all: &[Wall], radius: f64, p: &Vec3) {
        self.walls.clear();
        for (k, w) in all.iter().enumerate() {
            if touches_wall(w.gap(p, radius)) {
                self.walls.push(WallContact {
                    index: k as u16,
                    wall: *w,
                });
            }
        }
    }

    /// The support of a sphere resting on the contacts `triple` (indices
    /// into the normals: spheres, then walls).
    fn support_of(&self, triple: [usize; 3]) -> Support {
        let ns = self.contacts.len();
        if triple.iter().all(|&k| k < ns) {
            let mut ids = triple.map(|k| SphereId(self.contacts[k].id));
            ids.sort();
            return Support::Spheres(ids);
        }
        let spheres: Vec<SphereId> = triple
            .iter()
            .filter(|&&k| k < ns)
            .map(|&k| SphereId(self.contacts[k].id))
            .collect();
        let walls: Vec<u16> = triple
            .iter()
            .filter(|&&k| k >= ns)
            .map(|&k| self.walls[k - ns].index)
            .collect();
        Support::Walled(WalledSupport::new(&spheres, &walls))
    }

    /// All spheres (images) within contact tolerance of sphere `i`, of
    /// radius `radius`, at `p`.
    fn gather_contacts(&mut self, grid: &CellGrid, i: usize, radius: f64, p: &Vec3) {
        self.contacts.clear();
        let contacts = &mut self.contacts;
        grid.for_each_contact(*p, radius, i as u32, |id, centre, _, sigma| {
            contacts.push(Contact { id, centre, sigma });
        });
    }

    /// The face along which a degenerate equilibrium is left in the
    /// horizontal direction `e`. Candidates keep contacts tangent to `e`: one
    /// contact directly below (an apex) or a pair. Each is followed for a
    /// short probe length; the one that drops furthest without entering any
    /// other contact is taken (the second-order steepest descent). This
    /// decides, for example, that a sphere on three supports in one vertical
    /// plane rolls over the middle one and leaves the outer two.
    fn escape_face(&self, p: &Vec3, radius: f64, e: &Vec3, all_walls: &[Wall]) -> Face {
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
            let q = Path::new(p, radius, face, &self.contacts, &self.walls, e).at(ESCAPE_PROBE);
            let clear = self
                .contacts
                .iter()
                .all(|c| (q - c.centre).norm() >= c.sigma - GRAZE_TOL)
                && all_walls.iter().all(|w| w.gap(&q, radius) >= -GRAZE_TOL);
            let drop = p.z - q.z;
            if clear && best.is_none_or(|(_, d)| drop > d) {
                best = Some((face, drop));
            }
        }
        best.map(|(f, _)| f)
            .or(faces.first().copied())
            .unwrap_or(Face::Free)
    }

    /// Runs one segment from `p` along `face` in direction `dir` and returns
    /// the position at its first event. Every sphere image the segment could
    /// meet is left in `self.cands`, which therefore also holds every contact
    /// at the returned position.
    /// Projects a resting centre onto the supports `triple` (indices into
    /// the contacts), unless (with [`Settler::guard_projection`]) that would
    /// bring it closer to another contact it overlaps, or into one: a step of at most `CONTACT_TOL` each time, but
    /// a sphere settled again and again (the passes reading settles a
    /// sphere about ten times a cycle) would walk into that neighbour by
    /// the sum of its steps (an overlap of 1.05e-9, past `OVERLAP_TOL`,
    /// cycle 116 of the no-Monte-Carlo scene).
    fn project_resting(&self, p: &mut Vec3, triple: [usize; 3], radius: f64) {
        let mut q = *p;
        let ns = self.contacts.len();
        if triple.iter().all(|&k| k < ns) {
            project_onto(
                &mut q,
                triple.map(|k| self.contacts[k].centre),
                triple.map(|k| self.contacts[k].sigma),
            );
        } else {
            project_onto_mixed(
                &mut q,
                triple.map(|k| {
                    if k < ns {
                        Constraint::Sphere(self.contacts[k].centre, self.contacts[k].sigma)
                    } else {
                        let w = self.walls[k - ns].wall;
                        Constraint::Plane(w.normal, w.offset + radius)
                    }
                }),
            );
        }
        let deepens = self.guard_projection
            && self.contacts.iter().enumerate().any(|(k, c)| {
                if triple.contains(&k) {
                    return false;
                }
                let after = (q - c.centre).norm_squared();
                after < c.sigma * c.sigma && after < (*p - c.centre).norm_squared()
            });
        if !deepens {
            *p = q;
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn segment<const UNIT: bool>(
        &mut self,
        grid: &CellGrid,
        i: usize,
        radius: f64,
        p: &Vec3,
        face: Face,
        dir: &Vec3,
        all_walls: &[Wall],
    ) -> Vec3 {
        self.cands.clear();
        let c = &self.contacts;
        let ns = c.len();
        // The kept spheres' centres (a kept wall is no sphere to skip).
        let (kept_centres, count) = match face {
            Face::Free => ([Vec3::zeros(); 2], 0),
            Face::One(a) if a < ns => ([c[a].centre, c[a].centre], 1),
            Face::One(_) => ([Vec3::zeros(); 2], 0),
            Face::Two(a, b) if a < ns && b < ns => ([c[a].centre, c[b].centre], 2),
            Face::Two(a, _) if a < ns => ([c[a].centre, c[a].centre], 1),
            Face::Two(_, b) if b < ns => ([c[b].centre, c[b].centre], 1),
            Face::Two(_, _) => ([Vec3::zeros(); 2], 0),
        };
        let kept = &kept_centres[..count];
        let mut scan = Scan::<UNIT> {
            grid,
            skip: i as u32,
            radius,
            contacts: &self.contacts,
            kept,
            cands: &mut self.cands,
        };
        let mut path = Path::new(p, radius, face, &self.contacts, &self.walls, dir);
        path.limit_by_walls(all_walls, &self.walls);
        match path {
            Path::Fall(fall) => fall.first_event(&mut scan),
            Path::Line(line) => line.first_event(&mut scan),
            Path::Meridian(meridian) => meridian.first_event(&mut scan, p),
            Path::Circle(circle) => circle.first_event(&mut scan, p),
        }
    }
}

/// The horizontal escape a sphere in a degenerate equilibrium takes: any
/// direction, drawn from `tie`, where every one is (a zero escape: an apex);
/// the only one; or one of several, drawn from `tie`.
fn pick_escape(escapes: &[Vec3], tie: &mut impl TieBreak) -> Vec3 {
    if escapes.len() == 1 && escapes[0] == Vec3::zeros() {
        let a = TAU * tie.uniform();
        Vec3::new(a.cos(), a.sin(), 0.0)
    } else if escapes.len() == 1 {
        escapes[0]
    } else {
        let k = ((tie.uniform() * escapes.len() as f64) as usize).min(escapes.len() - 1);
        escapes[k]
    }
}
