//! `powder export ... --format vtk`: VTK XML PolyData for ParaView,
//! written with the vtkio crate (docs/data-format.md, "VTK export").
//!
//! Per stored frame of cycle C, in the output folder:
//! - `spheres_C.vtp`: a point (and a vertex cell) per sphere at its stored
//!   centre, with the per-sphere arrays of [`spheres`];
//! - `contacts_C.vtp`: a line per contact between two spheres, from the
//!   centre of the lower id to the nearest image of the other (so that no
//!   line crosses the periodic box), with the two ids as cell data;
//! - `supports_C.vtp`: a line per mutual-support pair (bridge pair), drawn
//!   the same way, with the pair's ids and its bridge's id;
//!
//! once, `box.vtp` (the periodic box's outline, from the base to above the
//! highest sphere of any frame exported), and `spheres.pvd`, `contacts.pvd`
//! and `supports.pvd`, the collections ParaView plays as a time series
//! (time = cycle). vtkio writes no collections: a `.pvd` is an XML list of
//! file names and times, written here.

use super::Frame;
use crate::store;
use analysis::bridges::{FrameBridges, bridges_with_shape, follow};
use analysis::{BULK_MARGIN, Slab};
use anyhow::{Context, Result, anyhow};
use packing_core::geometry::Vec3;
use packing_core::{CellGrid, Packing};
use std::collections::HashMap;
use std::path::Path;
use std::process::ExitCode;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataArray, DataSet, ElementType, IOBuffer, Piece,
    PolyDataPiece, Version, VertexNumbers, Vtk,
};

/// The bridges of a frame, per sphere: each member's bridge id and age and
/// whether that age is known (the bridge's birth was seen), and how many
/// bridges each sphere is a base sphere of (the `bridge_members` table's
/// roles).
#[derive(Debug, Clone, Default)]
struct BridgeOf {
    member: HashMap<u32, (i64, u32, bool)>,
    base: HashMap<u32, u32>,
}

/// Writes the VTK files of `picked` (a subset of `all`, the stored frames
/// in file order) into `out`.
pub(super) fn export(all: &[Frame], picked: &[&Frame], out: &Path) -> Result<ExitCode> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let started = std::time::Instant::now();
    let bridges = follow_bridges(all, picked);
    let mut previous: HashMap<u64, &Packing> = HashMap::new();
    for pair in all.windows(2) {
        previous.insert(pair[1].1, &pair[0].2);
    }
    let mut entries: [Vec<(u64, String)>; 3] = Default::default();
    let mut top: f64 = 0.0;
    for (k, (_, cycle, p)) in picked.iter().map(|f| (&f.0, f.1, &f.2)).enumerate() {
        top = top.max(p.max_height() + p.largest_radius());
        let contacts = contacts_of(p);
        let supports: Vec<(u32, u32)> = p.mutual_supports().collect();
        let of = &bridges[k];
        let files = [
            (
                format!("spheres_{cycle:06}.vtp"),
                spheres(p, previous.get(&cycle).copied(), of),
            ),
            (
                format!("contacts_{cycle:06}.vtp"),
                lines(p, &contacts, None),
            ),
            (
                format!("supports_{cycle:06}.vtp"),
                lines(p, &supports, Some(of)),
            ),
        ];
        for (slot, (name, vtk)) in files.into_iter().enumerate() {
            write_vtk(&out.join(&name), vtk)?;
            entries[slot].push((cycle, name));
        }
    }
    write_vtk(
        &out.join("box.vtp"),
        outline(picked[0].2.bbox.length(), top.ceil()),
    )?;
    for (slot, stem) in ["spheres", "contacts", "supports"].iter().enumerate() {
        write_pvd(&out.join(format!("{stem}.pvd")), &entries[slot])?;
    }
    println!(
        "wrote {} frames to {} in {:.2} s: spheres.pvd, contacts.pvd, supports.pvd (open in ParaView), box.vtp",
        picked.len(),
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

/// The bridges of each picked frame, followed over every stored frame up
/// to the last picked one (so that ids and ages are those of the run, not
/// of the exported range): per picked frame, each bridge member's bridge.
fn follow_bridges(all: &[Frame], picked: &[&Frame]) -> Vec<BridgeOf> {
    let last = picked.iter().map(|f| f.1).max().unwrap_or(0);
    let frames: Vec<FrameBridges> = all
        .iter()
        .filter(|f| f.1 <= last)
        .map(|(_, cycle, p)| {
            let mut pairs: Vec<(u32, u32)> = p.mutual_supports().collect();
            pairs.sort_unstable();
            FrameBridges {
                cycle: *cycle,
                bridges: bridges_with_shape(p),
                pairs,
                spheres: p.len(),
            }
        })
        .collect();
    let followed = follow(frames);
    let by_cycle: HashMap<u64, BridgeOf> = followed
        .frames
        .into_iter()
        .map(|(cycle, tracked)| {
            let mut of = BridgeOf::default();
            for t in tracked {
                for &m in &t.bridge.members {
                    of.member.insert(m, (t.id as i64, t.age, t.age_known));
                }
                for &b in &t.bridge.base {
                    *of.base.entry(b).or_default() += 1;
                }
            }
            (cycle, of)
        })
        .collect();
    picked
        .iter()
        .map(|f| by_cycle.get(&f.1).cloned().unwrap_or_default())
        .collect()
}

/// The sphere-sphere contacts of a frame (i < j), as the checks count
/// them (`packing_core::geometry::in_contact`).
fn contacts_of(p: &Packing) -> Vec<(u32, u32)> {
    let grid = CellGrid::from_packing(p);
    let mut out = Vec::new();
    for i in 0..p.len() {
        grid.for_each_contact(p.pos[i], p.radius[i], i as u32, |j, _, _, _| {
            if j as usize > i {
                out.push((i as u32, j));
            }
        });
    }
    out.sort_unstable();
    out
}

fn scalars(name: &str, components: u32, data: IOBuffer) -> Attribute {
    Attribute::DataArray(DataArray {
        name: name.into(),
        elem: ElementType::Scalars {
            num_comp: components,
            lookup_table: None,
        },
        data,
    })
}

/// The spheres of a frame with their arrays: `radius`; `id`; `image` (the
/// periodic image counters in x and y); `coordination` (contacts with
/// spheres and the base, as `analysis::coordination`); `bulk` (1 when the
/// centre lies in the bulk slab); `size_class` (`analysis::segregation`'s
/// classes); `displacement` (unwrapped, since the previous stored frame;
/// NaN for the first); `bridge_id` (-1 outside a bridge), `bridge_age`
/// (cycles, 0 outside), `bridge_age_known` and `bridge_base` (the bridges
/// the sphere supports from outside).
fn spheres(p: &Packing, before: Option<&Packing>, bridges: &BridgeOf) -> Vtk {
    let n = p.len();
    let points: Vec<f64> = p.pos.iter().flat_map(|r| [r.x, r.y, r.z]).collect();
    // The coordination pass's count (sphere contacts and the base).
    let coordination: Vec<u32> = analysis::coordination::contact_numbers(p)
        .into_iter()
        .map(|c| c as u32)
        .collect();
    let slab = Slab::bulk(p, BULK_MARGIN).ok();
    let bulk: Vec<u8> = p
        .pos
        .iter()
        .map(|c| u8::from(slab.is_some_and(|s| s.contains(c.z))))
        .collect();
    let (class, _) = analysis::segregation::classes_of(p);
    let displacement: Vec<f64> = (0..n)
        .flat_map(|i| match before {
            Some(b) if b.len() == n => {
                let d: Vec3 = p.unwrapped(i) - b.unwrapped(i);
                [d.x, d.y, d.z]
            }
            _ => [f64::NAN; 3],
        })
        .collect();
    let bridge = |i: usize| bridges.member.get(&(i as u32)).copied();
    let point = vec![
        scalars("radius", 1, IOBuffer::F64(p.radius.clone())),
        scalars("id", 1, IOBuffer::U32((0..n as u32).collect())),
        scalars(
            "image",
            2,
            IOBuffer::I32(p.image.iter().flat_map(|m| [m[0], m[1]]).collect()),
        ),
        scalars("coordination", 1, IOBuffer::U32(coordination)),
        scalars("bulk", 1, IOBuffer::U8(bulk)),
        scalars("size_class", 1, IOBuffer::U32(class)),
        Attribute::DataArray(DataArray {
            name: "displacement".into(),
            elem: ElementType::Vectors,
            data: IOBuffer::F64(displacement),
        }),
        scalars(
            "bridge_id",
            1,
            IOBuffer::I64((0..n).map(|i| bridge(i).map_or(-1, |b| b.0)).collect()),
        ),
        scalars(
            "bridge_age",
            1,
            IOBuffer::U32((0..n).map(|i| bridge(i).map_or(0, |b| b.1)).collect()),
        ),
        scalars(
            "bridge_age_known",
            1,
            IOBuffer::U8(
                (0..n)
                    .map(|i| u8::from(bridge(i).is_some_and(|b| b.2)))
                    .collect(),
            ),
        ),
        scalars(
            "bridge_base",
            1,
            IOBuffer::U32(
                (0..n as u32)
                    .map(|i| bridges.base.get(&i).copied().unwrap_or(0))
                    .collect(),
            ),
        ),
    ];
    poly(
        points,
        Some(cells((0..n as u64).map(|i| vec![i]))),
        None,
        Attributes {
            point,
            cell: Vec::new(),
        },
    )
}

/// A line per pair, from the lower id's centre to the nearest image of the
/// other, each with its own two points; cell data `i`, `j` and, for the
/// mutual supports (`bridges` given), `bridge_id`.
fn lines(p: &Packing, pairs: &[(u32, u32)], bridges: Option<&BridgeOf>) -> Vtk {
    let mut points = Vec::with_capacity(6 * pairs.len());
    for &(i, j) in pairs {
        let a = p.pos[i as usize];
        let b = a + p.bbox.separation(&a, &p.pos[j as usize]);
        points.extend([a.x, a.y, a.z, b.x, b.y, b.z]);
    }
    let mut cell = vec![
        scalars("i", 1, IOBuffer::U32(pairs.iter().map(|p| p.0).collect())),
        scalars("j", 1, IOBuffer::U32(pairs.iter().map(|p| p.1).collect())),
    ];
    if let Some(of) = bridges {
        cell.push(scalars(
            "bridge_id",
            1,
            IOBuffer::I64(
                pairs
                    .iter()
                    .map(|(i, _)| of.member.get(i).map_or(-1, |b| b.0))
                    .collect(),
            ),
        ));
    }
    poly(
        points,
        None,
        Some(cells(
            (0..pairs.len() as u64).map(|k| vec![2 * k, 2 * k + 1]),
        )),
        Attributes {
            point: Vec::new(),
            cell,
        },
    )
}

/// The outline of the box [0, l]^2 x [0, h]: its 8 corners and 12 edges.
fn outline(l: f64, h: f64) -> Vtk {
    let mut points = Vec::new();
    for k in 0..8u32 {
        let bit = |b: u32| f64::from((k >> b) & 1);
        points.extend([l * bit(0), l * bit(1), h * bit(2)]);
    }
    let mut edges = Vec::new();
    for a in 0..8u64 {
        for b in [1u64, 2, 4] {
            if a & b == 0 {
                edges.push(vec![a, a | b]);
            }
        }
    }
    poly(
        points,
        None,
        Some(cells(edges.into_iter())),
        Attributes::new(),
    )
}

fn cells(list: impl Iterator<Item = Vec<u64>>) -> VertexNumbers {
    let (mut connectivity, mut offsets) = (Vec::new(), Vec::new());
    for c in list {
        connectivity.extend(c);
        offsets.push(connectivity.len() as u64);
    }
    VertexNumbers::XML {
        connectivity,
        offsets,
    }
}

fn poly(
    points: Vec<f64>,
    verts: Option<VertexNumbers>,
    lines: Option<VertexNumbers>,
    data: Attributes,
) -> Vtk {
    Vtk {
        version: Version::new(),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(PolyDataPiece {
            points: IOBuffer::F64(points),
            verts,
            lines,
            polys: None,
            strips: None,
            data,
        }),
    }
}

/// Writes a VTK file whole or not at all (the one atomic writer).
fn write_vtk(path: &Path, vtk: Vtk) -> Result<()> {
    let empty = matches!(&vtk.data, DataSet::PolyData { pieces, .. }
        if pieces.iter().all(|p| matches!(p, Piece::Inline(q) if q.num_points() == 0)));
    let mut bytes = Vec::new();
    vtk.write_xml(&mut bytes)
        .map_err(|e| anyhow!("{}: cannot encode VTK ({e})", path.display()))?;
    if empty {
        // vtkio leaves a piece's zero counts out, and VTK's reader refuses
        // a piece without NumberOfPoints (a frame without mutual supports).
        let text = String::from_utf8_lossy(&bytes).replacen(
            "<Piece>",
            "<Piece NumberOfPoints=\"0\" NumberOfLines=\"0\">",
            1,
        );
        bytes = text.into_bytes();
    }
    store::write_bytes(path, &bytes, false)
}

/// A ParaView collection: each file at its time (the cycle).
fn write_pvd(path: &Path, entries: &[(u64, String)]) -> Result<()> {
    let mut text = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (cycle, name) in entries {
        text.push_str(&format!(
            "    <DataSet timestep=\"{cycle}\" group=\"\" part=\"0\" file=\"{name}\"/>\n"
        ));
    }
    text.push_str("  </Collection>\n</VTKFile>\n");
    store::write_bytes(path, text.as_bytes(), false)
}
