# Independent cross-check of powder's holes with scipy.spatial.Delaunay
# (Qhull): same frame, same image band, same bulk and box selection.
# Usage: python3 tests/qhull/holes_vs_qhull.py RUN_DIR CYCLE (after
# `powder analyze RUN_DIR`). Needs numpy, scipy, polars; not part of CI.
import sys, numpy as np, polars as pl
from scipy.spatial import Delaunay
run = sys.argv[1]; cyc = int(sys.argv[2])
import pyarrow.parquet as pq
L = float(pq.read_metadata(f"{run}/frames.parquet").metadata[b"powder.box_length"])
fr = pl.read_parquet(f"{run}/frames.parquet").filter(pl.col("cycle") == cyc)
vol = pl.read_parquet(f"{run}/analysis/volume.parquet").filter(pl.col("cycle") == cyc)
lo, hi = vol["slab_lo"][0], vol["slab_hi"][0]
p = fr.select("x", "y", "z").to_numpy()
band = 1.5
pts = []
for dx in (-1, 0, 1):
    for dy in (-1, 0, 1):
        q = p + np.array([dx * L, dy * L, 0.0])
        m = (q[:, 0] >= -band) & (q[:, 0] < L + band) & (q[:, 1] >= -band) & (q[:, 1] < L + band)
        pts.append(q[m])
pts = np.concatenate(pts)
d = Delaunay(pts)
t = pts[d.simplices]
a = t[:, 0]; u = t[:, 1] - a; v = t[:, 2] - a; w = t[:, 3] - a
vw = np.cross(v, w); wu = np.cross(w, u); uv = np.cross(u, v)
det = 2 * np.einsum("ij,ij->i", u, vw)
off = ((u * u).sum(1)[:, None] * vw + (v * v).sum(1)[:, None] * wu + (w * w).sum(1)[:, None] * uv) / det[:, None]
c = a + off; R = np.sqrt((off * off).sum(1))
keep = (c[:, 0] >= 0) & (c[:, 0] < L) & (c[:, 1] >= 0) & (c[:, 1] < L) & (c[:, 2] >= lo) & (c[:, 2] < hi)
mine = np.sort(R[keep] - 0.5)
ours = np.sort(pl.read_parquet(f"{run}/analysis/holes.parquet").filter(pl.col("cycle") == cyc)["radius"].to_numpy())
print(f"cycle {cyc}: scipy {len(mine)} bulk holes, powder {len(ours)}")
if len(mine) == len(ours):
    print(f"largest radius difference {np.abs(mine - ours).max():.2e}; min {ours.min():.6f}, mean {ours.mean():.4f}")
