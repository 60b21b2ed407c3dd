"""Reads a run's VTK export back with VTK's own XML reader and compares every
array with the run's Parquet tables (tests/vtk_check.sh makes the run, its
analysis and the export).

    python tests/vtk_check.py RUN_DIR VTK_DIR
"""

import sys
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

run, out = Path(sys.argv[1]), Path(sys.argv[2])
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)


def read(path):
    r = vtkXMLPolyDataReader()
    r.SetFileName(str(path))
    r.Update()
    if r.GetErrorCode() != 0 or r.GetOutput().GetNumberOfPoints() == 0 and "box" in path.name:
        raise SystemExit(f"{path}: VTK could not read it")
    return r.GetOutput()


def point_array(poly, name):
    a = poly.GetPointData().GetArray(name)
    if a is None:
        raise SystemExit(f"point array {name} missing")
    return vtk_to_numpy(a)


def cell_array(poly, name):
    a = poly.GetCellData().GetArray(name)
    if a is None:
        raise SystemExit(f"cell array {name} missing")
    return vtk_to_numpy(a)


def lines_of(poly):
    """The two point indices of each line cell."""
    lines = poly.GetLines()
    conn = vtk_to_numpy(lines.GetConnectivityArray())
    offs = vtk_to_numpy(lines.GetOffsetsArray())
    assert np.all(np.diff(offs) == 2), "every line has two points"
    return conn.reshape(-1, 2)


frames = pq.read_table(run / "frames.parquet").to_pydict()
cycles = pq.read_table(run / "cycles.parquet").to_pydict()
coordination = pq.read_table(run / "analysis" / "coordination.parquet").to_pydict()
members = pq.read_table(run / "analysis" / "bridge_members.parquet").to_pydict()
tracks = pq.read_table(run / "analysis" / "bridge_tracks.parquet").to_pydict()
box = float(pq.read_metadata(run / "frames.parquet").metadata[b"powder.box_length"])

by_cycle = defaultdict(list)
for k, c in enumerate(frames["cycle"]):
    by_cycle[c].append(k)
stored = sorted(by_cycle)
row_of_cycle = {c: k for k, c in enumerate(cycles["cycle"])}
coord_of_cycle = {c: k for k, c in enumerate(coordination["cycle"])}
bridge_of = defaultdict(dict)
base_of = defaultdict(lambda: defaultdict(int))
for c, b, i, role in zip(members["cycle"], members["bridge"], members["id"], members["role"]):
    if role == "member":
        bridge_of[c][i] = b
    else:
        base_of[c][i] += 1
age_of = {(c, b): (a, k) for c, b, a, k in zip(tracks["cycle"], tracks["bridge"], tracks["age"], tracks["age_known"])}

# The collections list every stored frame, in order, at its cycle.
for stem in ["spheres", "contacts", "supports"]:
    entries = ET.parse(out / f"{stem}.pvd").getroot().find("Collection")
    listed = [(int(d.get("timestep")), d.get("file")) for d in entries]
    check(listed == [(c, f"{stem}_{c:06d}.vtp") for c in stored], f"{stem}.pvd lists the frames")

previous = None
compared = 0
for c in stored:
    rows = by_cycle[c]
    n = len(rows)
    col = lambda name: np.array([frames[name][k] for k in rows])
    ids = col("id")
    order = np.argsort(ids)
    xyz = np.stack([col("x"), col("y"), col("z")], axis=1)[order]
    image = np.stack([col("image_x"), col("image_y")], axis=1)[order]
    radius = col("radius")[order] if "radius" in frames else np.full(n, 0.5)
    spheres = read(out / f"spheres_{c:06d}.vtp")
    pts = vtk_to_numpy(spheres.GetPoints().GetData())
    check(np.array_equal(pts, xyz), f"cycle {c}: centres")
    check(spheres.GetNumberOfVerts() == n, f"cycle {c}: a vertex per sphere")
    check(np.array_equal(point_array(spheres, "radius"), radius), f"cycle {c}: radius")
    check(np.array_equal(point_array(spheres, "id"), np.arange(n)), f"cycle {c}: id")
    check(np.array_equal(point_array(spheres, "image"), image), f"cycle {c}: image")
    unwrapped = xyz + np.concatenate([image * box, np.zeros((n, 1))], axis=1)
    disp = point_array(spheres, "displacement")
    if previous is None:
        check(np.all(np.isnan(disp)), f"cycle {c}: no displacement before the first frame")
    else:
        check(np.allclose(disp, unwrapped - previous, rtol=0, atol=1e-12), f"cycle {c}: displacement")
    previous = unwrapped
    # The bulk flag and the coordination against the coordination pass.
    k = coord_of_cycle[c]
    lo, hi = coordination["slab_lo"][k], coordination["slab_hi"][k]
    bulk = point_array(spheres, "bulk").astype(bool)
    check(np.array_equal(bulk, (xyz[:, 2] >= lo) & (xyz[:, 2] < hi)), f"cycle {c}: bulk flag")
    check(bulk.sum() == coordination["spheres"][k], f"cycle {c}: bulk spheres")
    coord = point_array(spheres, "coordination")
    check(abs(coord[bulk].mean() - coordination["mean"][k]) < 1e-12, f"cycle {c}: coordination")
    # The bridges against the bridge_tracks pass.
    bid = point_array(spheres, "bridge_id")
    age = point_array(spheres, "bridge_age")
    known = point_array(spheres, "bridge_age_known")
    want = bridge_of.get(c, {})
    check(
        {i: int(b) for i, b in enumerate(bid) if b >= 0} == want,
        f"cycle {c}: bridge ids ({(bid >= 0).sum()} members against {len(want)})",
    )
    base = point_array(spheres, "bridge_base")
    check(
        {i: int(k) for i, k in enumerate(base) if k > 0} == dict(base_of.get(c, {})),
        f"cycle {c}: bridge base spheres",
    )
    for i, b in want.items():
        a, kn = age_of[(c, b)]
        if age[i] != a or bool(known[i]) != kn:
            check(False, f"cycle {c}: sphere {i}'s bridge age")
            break
    # Contacts: each sphere's count less its base contact, summed, is twice
    # the lines; each line joins two spheres in contact.
    contacts = read(out / f"contacts_{c:06d}.vtp")
    on_base = np.array(col("on_base"))[order].astype(int)
    check(2 * contacts.GetNumberOfLines() == int(coord.sum() - on_base.sum()), f"cycle {c}: contact lines")
    ends = vtk_to_numpy(contacts.GetPoints().GetData())[lines_of(contacts)]
    sigma = radius[cell_array(contacts, "i")] + radius[cell_array(contacts, "j")]
    length = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1)
    check(np.all(np.abs(length - sigma) < 1e-9), f"cycle {c}: contact lines join touching spheres")
    # Mutual supports: as many as the cycle's row counts, each pair
    # supporting each other.
    supports = read(out / f"supports_{c:06d}.vtp")
    if c in row_of_cycle:
        check(supports.GetNumberOfLines() == cycles["mutual_supports"][row_of_cycle[c]], f"cycle {c}: support lines")
    sup = np.stack([col("support_a"), col("support_b"), col("support_c")], axis=1)[order]
    for i, j in zip(cell_array(supports, "i"), cell_array(supports, "j")):
        if j not in sup[i] or i not in sup[j]:
            check(False, f"cycle {c}: pair {i}, {j} is not mutual")
            break
    check(
        np.array_equal(cell_array(supports, "bridge_id"), np.array([want.get(int(i), -1) for i in cell_array(supports, "i")])),
        f"cycle {c}: support lines' bridges",
    )
    compared += 1

outline = read(out / "box.vtp")
check(outline.GetNumberOfPoints() == 8 and outline.GetNumberOfLines() == 12, "box outline")

if failures:
    print("\n".join(failures[:20]))
    raise SystemExit(f"vtk_check: {len(failures)} mismatches")
print(f"vtk_check: {compared} frames read back by VTK {__import__('vtk').vtkVersion.GetVTKVersion()}: every array matches the Parquet tables")
