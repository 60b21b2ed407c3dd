# scipy.spatial.Delaunay (Qhull) on the points of the holes benchmark: the
# 100,000-sphere deposit (seed 1, L = 70), raw and with the 1.5 image band.
# Usage: powder deposit --n 100000 --box 70 --seed 1 --out /tmp/big.parquet
#        python3 tests/qhull/delaunay_time.py /tmp/big.parquet
# Compare with `cargo bench -p analysis --bench passes -- n100000`.
import sys, time
import numpy as np, polars as pl
from scipy.spatial import Delaunay
df = pl.read_parquet(sys.argv[1])
L = 70.0
p = df.select("x", "y", "z").to_numpy()
band = 1.5
imgs = []
for dx in (-1, 0, 1):
    for dy in (-1, 0, 1):
        q = p + np.array([dx * L, dy * L, 0.0])
        m = (q[:, 0] >= -band) & (q[:, 0] < L + band) & (q[:, 1] >= -band) & (q[:, 1] < L + band)
        imgs.append(q[m])
pb = np.concatenate(imgs)
for name, pts in (("raw", p), ("band", pb)):
    best = 1e9
    for _ in range(3):
        t = time.perf_counter(); d = Delaunay(pts); best = min(best, time.perf_counter() - t)
    print(f"{name}: {len(pts)} points, {len(d.simplices)} tetrahedra, best of 3 {best:.3f} s, {len(d.simplices)/best/1e3:.0f} k tetrahedra/s")
