#!/usr/bin/env python3
"""Reads a sweep's dataset with each of pyarrow, polars and duckdb in ONE
call per table, and checks the three agree and that the numbers match the
sweep's summary table (docs/data-format.md, "Sweeps").

    python3 tests/dataset_check.py data/sweeps/quick

Run by .ci/run (tests/dataset_check.sh installs the readers into a virtual
environment in the cache folder)."""
import math
import sys
from pathlib import Path

import duckdb
import polars as pl
import pyarrow.dataset as ds
import pyarrow.parquet as pq

root = Path(sys.argv[1])
tables = sorted(p.name for p in (root / "tables").iterdir() if p.is_dir())
assert "cycles" in tables and "steady" in tables and len(tables) >= 16, tables
points = pq.read_table(root / "points.parquet").to_pylist()
assert all(p["status"] == "complete" for p in points), points
PARAMS = ["point"] + ["param_" + k for k in [
    "n", "box", "seed", "eps", "d", "e", "batch", "lateral", "monte_carlo",
    "stabilization", "cycles"]]

for t in tables:
    folder = root / "tables" / t
    glob = str(folder / "*.parquet")
    a = ds.dataset(folder, format="parquet", partitioning="hive").to_table()
    p = pl.scan_parquet(glob, hive_partitioning=True).collect()
    d = duckdb.sql(f"select * from read_parquet('{glob}', hive_partitioning = true)").pl()
    assert a.num_rows == p.height == d.height, (t, a.num_rows, p.height, d.height)
    assert a.column_names[: len(PARAMS)] == PARAMS, (t, a.column_names)
    assert p.columns == a.column_names == d.columns, t
    # Typed parameter columns, the same in every reader.
    assert p.schema["param_eps"] == pl.Float64 and p.schema["param_seed"] == pl.UInt64, p.schema
    assert p.schema["param_lateral"] == pl.Boolean and p.schema["param_stabilization"] == pl.String
    assert sorted(set(p["point"].to_list())) == [x["point"] for x in points], t
    for c in p.columns:
        if p.schema[c] in (pl.Float64, pl.UInt64, pl.UInt32):
            sa = pl.from_arrow(a.select([c])).to_series().sum()
            sp, sd = p[c].sum(), d[c].sum()
            assert sp == sd == sa or (math.isnan(sp) and math.isnan(sd)) or abs(sp - sd) <= 1e-9 * abs(sp), (t, c, sa, sp, sd)
    print(f"{t:<16} {p.height:>7} rows, {p.width} columns: pyarrow, polars, duckdb agree")

# The summary's steady phi is the mean of the volume table over its window.
summary = pl.read_parquet(root / "summary.parquet").filter(pl.col("quantity") == "phi")
vol = pl.scan_parquet(str(root / "tables" / "volume" / "*.parquet")).collect()
for row in summary.iter_rows(named=True):
    sel = vol.filter(
        (pl.col("point") == row["point"])
        & (pl.col("cycle") >= row["first_cycle"])
        & (pl.col("cycle") <= row["last_cycle"])
    )
    assert sel.height == row["frames"], (row, sel.height)
    assert abs(sel["phi"].mean() - row["mean"]) < 1e-12, (row, sel["phi"].mean())
via_duckdb = duckdb.sql(
    f"select point, avg(phi) as phi from read_parquet('{root}/tables/volume/*.parquet') v "
    f"join (select point as p, first_cycle, last_cycle from read_parquet('{root}/summary.parquet') "
    f"where quantity = 'phi') s on v.point = s.p and v.cycle between s.first_cycle and s.last_cycle "
    f"group by point order by point"
).fetchall()
for (pt, phi), row in zip(via_duckdb, summary.sort("point").iter_rows(named=True)):
    assert pt == row["point"] and abs(phi - row["mean"]) < 1e-12, (pt, phi, row)
print(f"summary: steady phi of {summary.height} points = the mean of their volume rows (polars and duckdb)")
