//! The walls near each sphere, so that the Monte Carlo's trial test reads
//! a few planes instead of all of a container's (48 for the default tube):
//! the walls' Verlet lists.
//!
//! Each sphere keeps the walls whose gap was at most [`REACH`] where its
//! list was made, and how far it has moved since. A wall off the list had a
//! gap above `REACH` there, and a gap shrinks by at most the distance moved,
//! so while the moves since and the trial's step add up to at most `REACH`
//! no wall off the list can be crossed: the list decides exactly what all
//! the walls would. Past that the list is made again where the sphere is.

use packing_core::geometry::Vec3;
use packing_core::{Container, Wall};

/// How near a wall must be to be listed: a fifth of a diameter, some ten
/// steps of the paper's d = 0.01 (a trial moves at most sqrt(3) d).
pub const REACH: f64 = 0.2;

/// The most walls a list holds; a sphere with more within reach (in a
/// corner of many faces) checks every wall.
const LISTED: usize = 8;

/// The walls' lists of a bed in a container.
#[derive(Debug, Clone)]
pub(crate) struct WallLists {
    walls: Vec<Wall>,
    near: Vec<[u16; LISTED]>,
    /// How many of `near` are listed; `u8::MAX` when every wall is checked.
    count: Vec<u8>,
    travel: Vec<f64>,
}

impl WallLists {
    /// The lists of the spheres at `pos` with radii `radius` (one radius for
    /// all when it has one entry), or none for a bed without walls.
    pub(crate) fn new(container: &Container, pos: &[Vec3], radius: &[f64]) -> Option<Self> {
        if !container.is_walled() {
            return None;
        }
        let n = pos.len();
        let mut lists = Self {
            walls: container.walls().to_vec(),
            near: vec![[0; LISTED]; n],
            count: vec![0; n],
            travel: vec![0.0; n],
        };
        for (i, at) in pos.iter().enumerate() {
            lists.make(i, at, radius_of(radius, i));
        }
        Some(lists)
    }

    fn make(&mut self, i: usize, at: &Vec3, r: f64) {
        let mut k = 0;
        for (w, wall) in self.walls.iter().enumerate() {
            if wall.gap(at, r) <= REACH {
                if k == LISTED {
                    self.count[i] = u8::MAX;
                    self.travel[i] = 0.0;
                    return;
                }
                self.near[i][k] = w as u16;
                k += 1;
            }
        }
        self.count[i] = k as u8;
        self.travel[i] = 0.0;
    }

    /// Whether sphere i, of radius `r`, may move from `from` to `to`: through
    /// no wall (touching allowed), as [`Container::admits`] decides.
    #[inline]
    pub(crate) fn admits(&mut self, i: usize, from: &Vec3, to: &Vec3, r: f64) -> bool {
        let step = (to - from).norm();
        // A step longer than the reach (d above 0.2 / sqrt 3) could cross a
        // wall the list leaves out: every wall decides it.
        if step > REACH {
            return self.walls.iter().all(|w| w.gap(to, r) >= 0.0);
        }
        if self.travel[i] + step > REACH {
            self.make(i, from, r);
        }
        if self.count[i] == u8::MAX {
            return self.walls.iter().all(|w| w.gap(to, r) >= 0.0);
        }
        self.near[i][..self.count[i] as usize]
            .iter()
            .all(|&w| self.walls[w as usize].gap(to, r) >= 0.0)
    }

    /// Sphere i was moved by `step`.
    #[inline]
    pub(crate) fn moved(&mut self, i: usize, step: f64) {
        self.travel[i] += step;
    }
}

fn radius_of(radius: &[f64], i: usize) -> f64 {
    if radius.len() == 1 {
        radius[0]
    } else {
        radius[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use packing_core::ContainerKind;

    /// Along random walks near and far from the walls of a 48-gon tube, the
    /// lists decide every trial as all the walls do.
    #[test]
    fn the_lists_decide_as_every_wall_does() {
        let c = Container::new(
            ContainerKind::Tube {
                diameter: 5.0,
                sides: 48,
            },
            1.0,
        )
        .unwrap();
        let [x0, y0] = c.origin();
        let mut state: u64 = 3;
        let mut rng = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut pos: Vec<Vec3> = (0..40)
            .map(|k| {
                let a = k as f64 * 0.7;
                let s = 1.9 + 0.1 * (k % 7) as f64 / 7.0;
                Vec3::new(x0 + s * a.cos(), y0 + s * a.sin(), 1.0)
            })
            .collect();
        let mut lists = WallLists::new(&c, &pos, &[0.5]).unwrap();
        let mut accepted = 0;
        for t in 0..200_000 {
            let i = t % pos.len();
            // Mostly steps of d = 0.02, one in ten of d = 0.5 (longer than
            // the reach).
            let d = if t % 10 == 0 { 1.0 } else { 0.04 };
            let step = Vec3::new(rng() - 0.5, rng() - 0.5, 0.0) * d;
            let to = pos[i] + step;
            let want = c.admits(&to, 0.5);
            assert_eq!(lists.admits(i, &pos[i], &to, 0.5), want, "trial {t}");
            if want {
                lists.moved(i, step.norm());
                pos[i] = to;
                accepted += 1;
            }
        }
        assert!(accepted > 50_000 && accepted < 199_000, "{accepted}");
    }
}
