//! Every tolerance of the workspace, in one place (docs/model.md section 6).
//!
//! Lengths are in sphere diameters. Positions in a bed some 30 diameters tall
//! carry a round-off of a few 1e-15 per operation; the kernel re-projects the
//! centre onto its contacts after every event, so errors do not accumulate
//! beyond about 1e-13. Every tolerance below sits orders of magnitude above
//! that and orders of magnitude below any physical length of the model
//! (Monte Carlo steps of 1e-2, gaps after dilation of order eps).

// The factors of the accuracy study's builds (build.rs): exactly 1 unless
// POWDER_SCALE_CONTACT_TOL, POWDER_SCALE_MOVE_TOL or
// POWDER_SCALE_ANGLE_WINDOW was set when the crate was built.
include!(concat!(env!("OUT_DIR"), "/tolerance_scales.rs"));

/// Two spheres touch when their centre distance is within this of 1. Three
/// orders above accumulated round-off, and an order below [`OVERLAP_TOL`]:
/// the kernel builds each path on its kept contacts at distance exactly 1,
/// which moves a centre found within this tolerance by up to this much, and
/// that move must never amount to an overlap the checks report (a Monte
/// Carlo phase leaves gaps of every size, some far below 1e-9). A random gap
/// left by a move of size 0.01 falls below it with probability about 1e-8.
pub const CONTACT_TOL: f64 = 1e-10 * CONTACT_SCALE;

/// Checks report an overlap when a centre distance is below `1 - OVERLAP_TOL`
/// (or a centre below `0.5 - OVERLAP_TOL`). The kernel keeps overlaps at
/// round-off level; this is the bound every stored configuration is held to.
pub const OVERLAP_TOL: f64 = 1e-9;

/// Widening of a neighbour search's reach beyond what its exactness
/// argument needs (the Monte Carlo's lists and grid, the checkerboard's
/// columns), so that the round-off of the squared distances it compares
/// (1e-15) can never leave out a sphere it must find. Not a tolerance of
/// the physics: a wider search finds more candidates, and each is then
/// tested by [`crate::geometry::overlapping`], at distance exactly 1.
pub const SEARCH_MARGIN: f64 = 1e-9;

/// A settle that moves a sphere less than this is no move: the stabilization
/// does not re-queue the spheres resting on it, so round-off (1e-15) cannot
/// keep the queue going. Two orders below [`CONTACT_TOL`], so that the
/// contacts of spheres left resting on it stay contacts.
pub const MOVE_TOL: f64 = 1e-12 * MOVE_SCALE;

/// A direction is "not into" a contact when its component along the contact
/// normal is above `-DIRECTION_TOL` (unit vectors, so this is an angle).
pub const DIRECTION_TOL: f64 = 1e-12;

/// A roll on two contacts is tangent to a third contact when its direction's
/// component along that contact's normal is within this. Tangential roots
/// are ill-conditioned (a double root: 1e-16 in a distance moves them by
/// 1e-8), so lattice-like beds make such near-tangencies at the 1e-8 level.
/// A roll that leaves such a contact to first order but curves back into it
/// re-enters it within about twice this, inside the kernel's window for
/// contacts being left ([`ANGLE_WINDOW`], the same 1e-6), where the
/// re-entry would not be seen; so there the roll's second order decides.
pub const TANGENT_TOL: f64 = 1e-6;

/// The deepest dip into a tangent contact (see [`TANGENT_TOL`]) that a roll
/// curving away from it may make: a roll that pushes into it to first order
/// by round-off's 1e-8 but leaves it at second order is allowed when the dip
/// is below this, three orders below [`OVERLAP_TOL`]. By the same rule, a
/// probe of the ways out of a degenerate equilibria (see
/// [`ESCAPE_TANGENT_TOL`]) is clear of a contact it ends no deeper than this
/// inside.
pub const GRAZE_TOL: f64 = 1e-12;

/// A contact is tangent to a horizontal escape direction `e` from a
/// degenerate equilibrium (see [`crate::stability::horizontal_escapes`]) when
/// `|n . e|` is within this, and it is directly below the sphere (an apex)
/// when the horizontal part of its normal is this short: the contacts the
/// motion along `e` may keep. Escapes are built perpendicular to the
/// horizontal parts of normals, so for a tangent contact the product is
/// round-off (1e-16); a contact further from tangent is left, or pushed
/// into, to first order.
pub const ESCAPE_TANGENT_TOL: f64 = 1e-9;

/// Two horizontal escape directions closer than this (unit vectors) are one
/// escape. Contacts whose normals have parallel horizontal parts (supports
/// in one vertical plane) give the same candidates to round-off, and
/// counting one twice would weigh it twice when the tie-break draws among
/// the escapes; distinct escapes differ by the angles between contacts.
pub const SAME_ESCAPE: f64 = 1e-9;

/// Circumcentres of adjacent Delaunay tetrahedra closer than this are one
/// hole (the default of the holes pass): the tetrahedra of cospherical
/// centres, which lattice-like beds make. Their circumcentres, computed from
/// centres that carry round-off, agree far better than this; merging to the
/// bound the positions themselves are trusted to ([`OVERLAP_TOL`]) is far
/// below any physical difference between two holes.
pub const CIRCUMCENTRE_TOL: f64 = 1e-9;

/// A sphere is stable only when the upward vertical is inside the cone of its
/// contact normals with every reaction above this (unit weight). Reactions
/// within it of zero are the degenerate equilibria of docs/model.md section 3
/// (apex, saddle, edge of the support triangle): the sphere rolls off.
pub const REACTION_TOL: f64 = 1e-9;

/// Bound on kernel events for one settle call. A deposit's settle takes a
/// handful; a chain of thousands means something is wrong, and the call
/// returns an error naming the sphere instead of looping.
pub const MAX_SETTLE_EVENTS: usize = 10_000;

/// Events after which a settle still moving is taken to be caught at the
/// boundary between two faces (a path that leads nowhere, chosen again and
/// again) and the kernel starts excluding the faces whose paths move it by
/// less than [`MOVE_TOL`] (`settle::Settler::settle`). Real settles take
/// tens of events; a tenth of [`MAX_SETTLE_EVENTS`] leaves every settle
/// that ever came to rest untouched and the rescue room to work.
pub const RESCUE_AFTER: usize = MAX_SETTLE_EVENTS / 10;

/// Roots of a contact equation along an arc closer than this (radians) to the
/// segment's start are taken to belong to a contact already touching there.
/// Round-off of 1e-16 in a squared distance moves a tangential root by about
/// 1e-8; a real re-contact this close would overlap by less than 1e-12.
pub const ANGLE_WINDOW: f64 = 1e-6 * ANGLE_SCALE;

/// The longest arc (radians) on which the kernel compares roots by the signs
/// of sines rather than by angles: short of a half turn, where those signs
/// stop telling before from after.
pub const SINES_ARC: f64 = std::f64::consts::PI - 1e-6;

/// Two contact normals closer than this (as the sine of their angle) to
/// parallel or antiparallel give no two-contact roll: the circle of the pair
/// shrinks to a point, and its axis would be round-off.
pub const DEGENERATE_PAIR: f64 = 1e-6;

/// Rates of descent closer than this are a tie between faces (then the
/// second order chooses). Rates come from unit normals to round-off (1e-16);
/// a difference this small is noise, one larger is a real preference.
pub const TIE_RATE: f64 = 1e-9;
