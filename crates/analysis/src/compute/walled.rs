//! The pass of beds in a container: the volume fraction against the
//! distance from the wall, and the contacts with walls (docs/model.md
//! section 7.11).

use super::common::*;
use crate::pass::{Beds, FrameNeed, Frames, Pass, Source};
use crate::table::{Column, PassOutput, Table};
use crate::walls::{SHELL, Shell, WallContacts, wall_contacts, wall_profile};

/// The bed against its walls.
pub const WALLS: Pass = Pass {
    name: "walls",
    about: "A bed against its container's walls: phi against the distance from the wall, wall contacts",
    version: 1,
    tables: &["wall_contacts", "wall_profile"],
    params: |_| {
        serde_json::json!({
            "margin": crate::BULK_MARGIN,
            "shell": SHELL,
        })
    },
    frames: FrameNeed::Any,
    source: Source::Frames(|f, from, progress| walls(f, from, progress)),
    beds: Beds::Walled("a periodic bed has no walls"),
};

/// `wall_contacts` (per frame: the bulk spheres' sphere and wall contacts)
/// and `wall_profile` (per frame and shell: phi and the centres' density
/// against the distance from the wall).
fn walls(
    frames: Frames,
    from_cycle: u64,
    progress: &dyn Progress,
) -> Result<PassOutput, PassError> {
    let rows: Vec<(u64, WallContacts, Vec<Shell>)> =
        per_frame("walls", frames, progress, |c, p| {
            let slab = crate::slab::Slab::bulk(p, crate::BULK_MARGIN)?;
            Ok::<_, crate::SlabError>((c, wall_contacts(p, slab), wall_profile(p, slab)))
        })?;
    let col = |f: fn(&WallContacts) -> f64| Column::F64(rows.iter().map(|r| f(&r.1)).collect());
    let main = Table::new(
        "wall_contacts",
        vec![
            ("cycle", Column::U64(rows.iter().map(|r| r.0).collect())),
            (
                "spheres",
                Column::U64(rows.iter().map(|r| r.1.spheres as u64).collect()),
            ),
            ("sphere_contacts", col(|w| w.sphere_contacts)),
            ("wall_contacts", col(|w| w.wall_contacts)),
            ("at_wall", col(|w| w.at_wall)),
            (
                "sphere_contacts_at_wall",
                col(|w| w.sphere_contacts_at_wall),
            ),
            ("sphere_contacts_inside", col(|w| w.sphere_contacts_inside)),
        ],
    );
    let shells: Vec<(u64, Shell)> = rows
        .iter()
        .flat_map(|r| r.2.iter().map(move |s| (r.0, *s)))
        .collect();
    let profile = Table::new(
        "wall_profile",
        vec![
            ("cycle", Column::U64(shells.iter().map(|s| s.0).collect())),
            ("s_lo", Column::F64(shells.iter().map(|s| s.1.lo).collect())),
            (
                "s_hi",
                Column::F64(shells.iter().map(|s| s.1.lo + SHELL).collect()),
            ),
            ("phi", Column::F64(shells.iter().map(|s| s.1.phi).collect())),
            (
                "centres",
                Column::F64(shells.iter().map(|s| s.1.centres).collect()),
            ),
        ],
    );
    Ok(PassOutput {
        summary: mean_line(
            "wall contacts per bulk sphere",
            rows.iter().map(|r| (r.0, r.1.wall_contacts)),
            from_cycle,
        ),
        tables: vec![main, profile],
    })
}
