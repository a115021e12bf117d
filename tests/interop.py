#!/usr/bin/env python3
"""Reads a washboard session with pandas, polars and DuckDB, without any
washboard code, and checks that the three agree with session.toml.

    python3 tests/interop.py fixtures/sessions/ripples-import

Needs: pip install pandas pyarrow polars duckdb  (.ci/run installs them).
"""
import sys
import tomllib
from pathlib import Path

import duckdb
import pandas as pd
import polars as pl


def main(session: Path) -> None:
    meta = tomllib.loads((session / "session.toml").read_text())
    assert meta["status"] in ("complete", "aborted", "recovered"), meta["status"]

    rotations = pd.read_parquet(session / "rotations.parquet")
    profiles_pd = pd.read_parquet(session / "profiles.parquet")
    profiles_pl = pl.read_parquet(session / "profiles.parquet")
    profiles_db = duckdb.sql(
        f"SELECT rotation, count(*) AS n, avg(height_m) AS mean_height_m "
        f"FROM '{session / 'profiles.parquet'}' GROUP BY rotation ORDER BY rotation"
    ).df()

    assert list(profiles_pd.columns) == ["rotation", "x_m", "height_m"], profiles_pd.columns
    assert profiles_pl.schema["rotation"] == pl.UInt32
    assert profiles_pl.schema["height_m"] == pl.Float64
    assert len(profiles_pd) == rotations["profile_samples"].sum()
    assert (profiles_db["n"].to_numpy() == rotations["profile_samples"].to_numpy()).all()
    by_pd = profiles_pd.groupby("rotation")["height_m"].mean().to_numpy()
    assert abs(by_pd - profiles_db["mean_height_m"].to_numpy()).max() < 1e-15
    circumference = meta["run"]["circumference_m"]
    assert profiles_pd["x_m"].between(0, circumference, inclusive="left").all()
    wheel = pl.read_parquet(session / "wheel.parquet")
    assert wheel.columns == ["rotation", "t_s", "x_m", "z_m", "in_contact"], wheel.columns
    print(
        f"interop ok: {session}: {len(rotations)} rotations, {len(profiles_pd)} profile rows "
        "read alike by pandas, polars and DuckDB"
    )


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "fixtures/sessions/ripples-import"))
