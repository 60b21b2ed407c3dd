//! The rows of a frame file, batch by batch: each column checked for type
//! and nulls, each row for its place in the frames and its values.

use super::column;
use crate::store::{MAX_IMAGE, WALL_SUPPORT};
use anyhow::{Result, bail};
use arrow::array::{
    Array, BooleanArray, Float64Array, Int32Array, RecordBatch, StringArray, UInt32Array,
    UInt64Array,
};
use packing_core::geometry::Vec3;
use packing_core::{Container, Packing, PeriodicBox, SphereId, Support, WalledSupport};
use std::path::Path;

/// The columns of one batch of a frame file.
pub(super) struct FrameColumns<'a> {
    /// `run_id`.
    run: &'a StringArray,
    /// `cycle`.
    cycle: &'a UInt64Array,
    /// `id`.
    id: &'a UInt32Array,
    /// `x`, `y`, `z`.
    xyz: [&'a Float64Array; 3],
    /// `image_x`, `image_y`.
    image: [&'a Int32Array; 2],
    /// `on_base`.
    on_base: &'a BooleanArray,
    /// `support_a`, `support_b`, `support_c`.
    sups: [&'a UInt32Array; 3],
    /// `radius`, in the files of a bed with sizes.
    radius: Option<&'a Float64Array>,
}

impl<'a> FrameColumns<'a> {
    /// The columns of batch `b`, checked for type and (but the supports)
    /// for nulls.
    pub(super) fn of(path: &Path, b: &'a RecordBatch) -> Result<FrameColumns<'a>> {
        let f = path.display();
        let run = column::<StringArray>(path, b, "run_id")?;
        let cycle = column::<UInt64Array>(path, b, "cycle")?;
        let id = column::<UInt32Array>(path, b, "id")?;
        let (x, y, z) = (
            column::<Float64Array>(path, b, "x")?,
            column::<Float64Array>(path, b, "y")?,
            column::<Float64Array>(path, b, "z")?,
        );
        let (ix, iy) = (
            column::<Int32Array>(path, b, "image_x")?,
            column::<Int32Array>(path, b, "image_y")?,
        );
        let on_base = column::<BooleanArray>(path, b, "on_base")?;
        let sups = [
            column::<UInt32Array>(path, b, "support_a")?,
            column::<UInt32Array>(path, b, "support_b")?,
            column::<UInt32Array>(path, b, "support_c")?,
        ];
        // Frames of unit spheres have no radius column.
        let radius = match b.column_by_name("radius") {
            None => None,
            Some(_) => {
                let r = column::<Float64Array>(path, b, "radius")?;
                if let Some(k) = (0..r.len()).find(|&k| r.is_null(k)) {
                    bail!("{f}: row {k}: column `radius` is null");
                }
                Some(r)
            }
        };
        // Only the support columns may hold nulls.
        let required: [(&str, &dyn Array); 9] = [
            ("run_id", run),
            ("cycle", cycle),
            ("id", id),
            ("x", x),
            ("y", y),
            ("z", z),
            ("image_x", ix),
            ("image_y", iy),
            ("on_base", on_base),
        ];
        if let Some((name, a)) = required.iter().find(|(_, a)| a.null_count() > 0) {
            let r = (0..a.len()).find(|&r| a.is_null(r)).unwrap_or(0);
            bail!("{f}: row {r}: column `{name}` is null");
        }
        Ok(FrameColumns {
            run,
            cycle,
            id,
            xyz: [x, y, z],
            image: [ix, iy],
            on_base,
            sups,
            radius,
        })
    }

    /// Adds row `r` to `frames`: to the last frame, or to a new one when
    /// the row starts the next cycle.
    pub(super) fn append_row(
        &self,
        path: &Path,
        r: usize,
        bbox: PeriodicBox,
        container: &Container,
        frames: &mut Vec<(String, u64, Packing)>,
    ) -> Result<()> {
        let f = path.display();
        let (rid, cyc) = (self.run.value(r), self.cycle.value(r));
        let start_new = frames
            .last()
            .is_none_or(|(fr, fc, _)| *fc != cyc || fr != rid);
        if start_new {
            if let Some((fr, fc, _)) = frames.last() {
                if fr != rid {
                    bail!(
                        "{f}: row {r}: column `run_id` = {rid:?} after {fr:?}: a frame file holds one run"
                    );
                }
                if cyc <= *fc {
                    bail!(
                        "{f}: row {r}: column `cycle` = {cyc} after {fc}: frames must be in increasing cycle order"
                    );
                }
            }
            let mut p = Packing::new(bbox);
            p.container = container.clone();
            frames.push((rid.to_string(), cyc, p));
        }
        let p = &mut frames.last_mut().expect("a frame was just pushed").2;
        let i = self.id.value(r);
        if i as usize != p.len() {
            bail!(
                "{f}: row {r}: column `id` = {i} out of order in cycle {cyc} (expected {})",
                p.len()
            );
        }
        let pos = self.position(path, r, i, bbox.length())?;
        let image = self.image_of(path, r, i)?;
        let support = self.support(path, r, i, container.walls().len())?;
        p.pos.push(pos);
        p.image.push(image);
        p.support.push(support);
        let radius = match self.radius {
            None => packing_core::geometry::UNIT_RADIUS,
            Some(col) => {
                let r = col.value(r);
                packing_core::packing::check_radius(r).map_err(|e| {
                    anyhow::anyhow!("{f}: row {r}: sphere {i}: column `radius`: {e}")
                })?
            }
        };
        p.radius.push(radius);
        Ok(())
    }

    /// The centre of sphere `i` in row `r`: finite, x and y in [0, `l`),
    /// z not below the base.
    fn position(&self, path: &Path, r: usize, i: u32, l: f64) -> Result<Vec3> {
        let f = path.display();
        let [x, y, z] = self.xyz;
        let pos = Vec3::new(x.value(r), y.value(r), z.value(r));
        for (name, v) in [("x", pos.x), ("y", pos.y), ("z", pos.z)] {
            if !v.is_finite() {
                bail!("{f}: row {r}: sphere {i}: column `{name}` = {v} is not finite");
            }
        }
        for (name, v) in [("x", pos.x), ("y", pos.y)] {
            if !(0.0..l).contains(&v) {
                bail!("{f}: row {r}: sphere {i}: column `{name}` = {v} is outside [0, L = {l})");
            }
        }
        if pos.z < 0.0 {
            bail!(
                "{f}: row {r}: sphere {i}: column `z` = {} is below the base",
                pos.z
            );
        }
        Ok(pos)
    }

    /// The image counters of sphere `i` in row `r`, within [`MAX_IMAGE`].
    fn image_of(&self, path: &Path, r: usize, i: u32) -> Result<[i32; 2]> {
        let f = path.display();
        let [ix, iy] = self.image;
        let image = [ix.value(r), iy.value(r)];
        for (name, m) in [("image_x", image[0]), ("image_y", image[1])] {
            if m.unsigned_abs() > MAX_IMAGE as u32 {
                bail!(
                    "{f}: row {r}: sphere {i}: column `{name}` = {m}: must be within +/-{MAX_IMAGE}"
                );
            }
        }
        Ok(image)
    }

    /// The support of sphere `i` in row `r`: the base, three other spheres
    /// in increasing id, spheres and walls of the container's `walls` (see
    /// [`WALL_SUPPORT`]), or none.
    fn support(&self, path: &Path, r: usize, i: u32, walls: usize) -> Result<Support> {
        let f = path.display();
        let sups = self.sups;
        Ok(if self.on_base.value(r) {
            Support::Base
        } else if sups.iter().all(|s| s.is_valid(r)) {
            let t = [0, 1, 2].map(|k| sups[k].value(r));
            if !(t[0] < t[1] && t[1] < t[2]) || t.contains(&i) {
                bail!(
                    "{f}: row {r}: sphere {i}: supports {t:?} must be three other spheres (or walls) in increasing id"
                );
            }
            if t[2] >= WALL_SUPPORT {
                let spheres: Vec<SphereId> = t
                    .iter()
                    .filter(|&&k| k < WALL_SUPPORT)
                    .map(|&k| SphereId(k))
                    .collect();
                let ws: Vec<u16> = t
                    .iter()
                    .filter(|&&k| k >= WALL_SUPPORT)
                    .map(|&k| (k - WALL_SUPPORT) as u16)
                    .collect();
                if let Some(w) = ws.iter().find(|&&w| w as usize >= walls) {
                    bail!(
                        "{f}: row {r}: sphere {i}: support {} names wall {w}, but the container has {walls} walls",
                        WALL_SUPPORT + *w as u32
                    );
                }
                return Ok(Support::Walled(WalledSupport::new(&spheres, &ws)));
            }
            Support::Spheres(t.map(SphereId))
        } else {
            Support::None
        })
    }
}
