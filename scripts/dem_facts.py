"""Facts of one DEM pass session that do not depend on `analyze`, and
analyze's per-pass metrics beside them; shared by dem_grain_size.py and
dem_wavelength.py.

A session is a `washboard run` directory of a DEM scene with a wheel
(session.toml, profiles.parquet, wheel.parquet; analysis/ after
`washboard analyze` or `washboard sweep collect`). Needs pandas, numpy and
pyarrow.

Per pass:
- `rms_mm`: the bed profile's standard deviation about its mean;
- `smooth_rms_mm`: the same after a running mean over SMOOTH_M (40 mm:
  five 8 mm grains, two and a half 16 mm grains), so that grain-scale
  texture, which scales with the grain, is mostly removed and what is
  left is the ripples;
- `spectral_wavelength_mm`: the box length over the whole number of
  wavelengths n (n = 1 .. box / 100 mm) with the most power in the
  smoothed profile; the box is periodic, so these are the only
  wavelengths a bed can carry;
- analyze's `pattern`, `ripple_count`, `wavelength_m`, `amplitude_m`,
  `drift_m_per_rotation` (missing where analyze found no pattern);
- `airborne`: the fraction of the wheel's samples out of contact.

Per session, `lagged_drift_mm_per_pass(h, x, lag)`: the shift that best
correlates the smoothed bed of pass k with that of pass k + lag, with the
wheel's start and end (its landing crater, fixed in x) left out (0.3 m
either side, at most a tenth of the box), divided by lag, as a median
over k.
"""
import math
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd

SMOOTH_M = 0.04
CRATER_M = 0.3
BASE_GRAIN_M = 0.008


def scene_value(session, key, default):
    text = (Path(session) / "session.toml").read_text()
    m = re.search(rf"^\s*{key}\s*=\s*([0-9.eE+-]+)", text, re.M)
    return float(m.group(1)) if m else default


def closed_sessions(outs):
    """The closed sessions (those with their Parquet tables) under
    OUT/runs/*/session of every sweep directory OUT, sorted; exits naming
    the directories when there is none."""
    runs = sorted(r / "session" for out in outs for r in (Path(out) / "runs").glob("*")
                  if (r / "session" / "profiles.parquet").exists())
    if not runs:
        sys.exit("no finished session under " + ", ".join(f"{o}/runs/*/session" for o in outs))
    return runs


def mode_limit(box_m, modes):
    """The highest mode n the spectra look at: wavelengths down to 100 mm,
    within the `modes` an rfft of the profile has."""
    return max(1, min(modes - 1, int(box_m / 0.1)))


def describe(session):
    """The scene's numbers that tell sessions apart."""
    text = (Path(session) / "session.toml").read_text()
    coarse = scene_value(session, "coarse_factor", 1.0)
    grain = scene_value(session, "grain_diameter_m", BASE_GRAIN_M)
    return {
        "session": str(session),
        "speed_m_s": scene_value(session, "wheel_speed_m_s", math.nan),
        "seed": int(scene_value(session, "seed", 0)),
        "grain_mm": 1000 * grain * coarse,
        "wheel_density_ratio": scene_value(session, "wheel_density_ratio", 0.2),
        "wheel_g": 1000 * scene_value(session, "wheel_mass_kg", math.nan),
        "box_m": scene_value(session, "periodic_length_m", math.nan),
        "active_zone": re.search(r"^\s*active_zone\s*=\s*true", text, re.M) is not None,
    }


def froude(session):
    """The paper's penetration length and Froude number for the wheel of a
    session: L1 = sqrt(m / rho), with m the wheel's mass and rho the bed's
    2D density (kg/m^2: the grains' mass over the box times the bed's mean
    height after pass 0, so the packing is in it), and Fr = (v^2/g) / L1.
    The paper (p. 3) argues lambda / (v^2/g) = f(Fr): runs at one Fr, with
    any wheel or speed, should have one lambda / (v^2/g). NaN where the
    session has no grain snapshot to weigh the bed from."""
    session = Path(session)
    m = scene_value(session, "wheel_mass_kg", math.nan)
    v = scene_value(session, "wheel_speed_m_s", math.nan)
    g = scene_value(session, "gravity_m_s2", 9.81)
    box = scene_value(session, "periodic_length_m", math.nan)
    wheel_radius = 0.5 * scene_value(session, "wheel_diameter_m", math.nan)
    if not (session / "grains.parquet").exists():
        return {"rho_kg_m2": math.nan, "l1_m": math.nan, "froude": math.nan}
    grains = pd.read_parquet(session / "grains.parquet", columns=["t_s", "radius_m", "mass_kg"])
    first = grains[grains["t_s"] == grains["t_s"].min()]
    # The wheel is a body of the snapshot too; it is not bed. It is told
    # by its radius, many grains across (its mass need not exceed a
    # coarse grain's).
    bed_mass = first["mass_kg"][first["radius_m"] < 0.5 * wheel_radius].sum()
    p = pd.read_parquet(session / "profiles.parquet", columns=["rotation", "height_m"])
    height = p["height_m"][p["rotation"] == p["rotation"].min()].mean()
    rho = bed_mass / (box * height)
    l1 = math.sqrt(m / rho)
    return {"rho_kg_m2": rho, "l1_m": l1, "froude": v * v / g / l1}


def bed(session):
    """(h, x): heights [pass, point] about each pass's mean, and x."""
    p = pd.read_parquet(Path(session) / "profiles.parquet", columns=["rotation", "x_m", "height_m"])
    p = p.sort_values(["rotation", "x_m"])
    n_rot = p["rotation"].nunique()
    h = p["height_m"].to_numpy().reshape(n_rot, -1)
    x = p["x_m"].to_numpy()[: h.shape[1]]
    return h - h.mean(axis=1, keepdims=True), x


def smooth(h, x):
    """Periodic running mean over SMOOTH_M."""
    n, dx = len(x), x[1] - x[0]
    k = max(1, int(round(SMOOTH_M / dx)))
    kernel = np.r_[np.ones(k) / k, np.zeros(n - k)]
    s = np.real(np.fft.ifft(np.fft.fft(h, axis=1) * np.fft.fft(kernel), axis=1))
    return s - s.mean(axis=1, keepdims=True)


def spectral_wavelength_m(s, x):
    n, dx = len(x), x[1] - x[0]
    box = n * dx
    power = np.abs(np.fft.rfft(s, axis=1)) ** 2
    top = mode_limit(box, power.shape[1])
    peak = 1 + np.argmax(power[:, 1 : top + 1], axis=1)
    return box / peak


def lagged_drift_mm_per_pass(s, x, lag):
    n, dx = len(x), x[1] - x[0]
    box = n * dx
    if s.shape[0] <= lag:
        return math.nan
    crater = min(CRATER_M, 0.1 * box)
    keep = (x > crater) & (x < box - crater)
    window = np.where(keep, 1.0, 0.0)
    shifts = []
    for k in range(s.shape[0] - lag):
        a = s[k] * window
        b = s[k + lag]
        # corr[j] = sum_i a[i] b[i + j]: how far pass k + lag's bed moved.
        corr = np.real(np.fft.ifft(np.conj(np.fft.fft(a)) * np.fft.fft(b)))
        j = int(np.argmax(corr))
        if j > n // 2:
            j -= n
        shifts.append(j * dx)
    return 1000 * float(np.median(shifts)) / lag


def per_pass(session):
    """One row a pass: the facts above."""
    session = Path(session)
    h, x = bed(session)
    s = smooth(h, x)
    rows = pd.DataFrame({
        "rotation": np.arange(h.shape[0]),
        "rms_mm": 1000 * h.std(axis=1),
        "smooth_rms_mm": 1000 * s.std(axis=1),
        "spectral_wavelength_mm": 1000 * spectral_wavelength_m(s, x),
    })
    wheel = pd.read_parquet(session / "wheel.parquet", columns=["rotation", "in_contact"])
    air = (~wheel["in_contact"].astype(bool)).groupby(wheel["rotation"]).mean()
    rows["airborne"] = rows["rotation"].map(air)
    metrics_file = session / "analysis" / "metrics.parquet"
    if metrics_file.exists():
        m = pd.read_parquet(metrics_file)[
            ["rotation", "pattern", "ripple_count", "wavelength_m", "amplitude_m", "drift_m_per_rotation"]
        ]
        rows = rows.merge(m, on="rotation", how="left")
        off = ~rows["pattern"].fillna(False).astype(bool)
        for c in ("ripple_count", "wavelength_m", "amplitude_m", "drift_m_per_rotation"):
            rows.loc[off, c] = np.nan
    else:
        raise SystemExit(f"{session}: no analysis/metrics.parquet; run `washboard analyze {session}` first")
    return rows, s, x


def window_summary(rows, first, last):
    """Medians over passes first..last (inclusive) of the per-pass facts;
    analyze's metrics over the passes in which it found a pattern."""
    w = rows[(rows["rotation"] >= first) & (rows["rotation"] <= last)]
    return {
        "passes": f"{first}-{last}",
        "pattern": float(w["pattern"].astype(float).mean()),
        "count": float(w["ripple_count"].median()),
        "wavelength_mm": 1000 * float(w["wavelength_m"].median()),
        "amplitude_mm": 1000 * float(w["amplitude_m"].median()),
        "drift_mm_per_pass": 1000 * float(w["drift_m_per_rotation"].median()),
        "rms_mm": float(w["rms_mm"].median()),
        "smooth_rms_mm": float(w["smooth_rms_mm"].median()),
        "spectral_wavelength_mm": float(w["spectral_wavelength_mm"].median()),
        "airborne": float(w["airborne"].mean()),
    }


def flights(session):
    """The wheel's flights: one row a stretch of consecutive airborne
    samples within a pass (rotation, length_mm along the track). A flight
    still going at the end of a pass is cut there."""
    w = pd.read_parquet(Path(session) / "wheel.parquet", columns=["rotation", "x_m", "in_contact"])
    box = scene_value(session, "periodic_length_m", math.nan)
    rows = []
    for rot, g in w.groupby("rotation", sort=True):
        air = ~g["in_contact"].astype(bool).to_numpy()
        x = g["x_m"].to_numpy()
        edges = np.diff(np.r_[0, air.astype(int), 0])
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        for a, b in zip(starts, ends):
            # From the last sample in contact before to the first after.
            x0 = x[a - 1] if a > 0 else x[a]
            x1 = x[b] if b < len(x) else x[b - 1]
            # x is taken modulo the periodic box.
            rows.append((rot, 1000 * ((x1 - x0) % box)))
    return pd.DataFrame(rows, columns=["rotation", "length_mm"])


def flight_summary(f, first, last):
    """Mean and median flight, the length-weighted mean (sum l^2 / sum l: the
    flight a point of the track most likely lies under) over passes
    first..last, and take-offs a pass."""
    w = f[(f["rotation"] >= first) & (f["rotation"] <= last)]["length_mm"]
    passes = last - first + 1
    if w.empty:
        return {"flight_mean_mm": math.nan, "flight_median_mm": math.nan, "flight_weighted_mm": math.nan,
                "takeoffs_per_pass": 0.0}
    return {
        "flight_mean_mm": float(w.mean()),
        "flight_median_mm": float(w.median()),
        "flight_weighted_mm": float((w**2).sum() / w.sum()),
        "takeoffs_per_pass": len(w) / passes,
    }
