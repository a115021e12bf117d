"""docs/hierarchy.csv from the sessions scripts/hierarchy.sh made.

usage: python3 hierarchy_table.py OUT_DIR LEVEL...

Per level: wall seconds per pass (printed by `washboard run`; the machine
is shared, so read them as ratios between levels run one after the other)
and the ripple metrics of `washboard analyze` (SESSION/analysis/
metrics.parquet), averaged over the passes of the second half of the run
in which the analysis detects a pattern: ripple count, wavelength,
amplitude, drift per pass. Single passes of a short DEM run are too noisy
to compare (the count jumps between 3 and 13 from one pass to the next).
Errors are against the level above, all relative so that one chart takes
them (`washboard plot --bench model-hierarchy`): count, wavelength and
amplitude as (level - above) / above, drift as |drift - above| / above's
wavelength (the error in the pattern's advance per pass, in wavelengths).
"""
import re
import sys

import pandas as pd

NAMES = {1: "1 full DEM", 2: "2 active zone", 3: "3 coarse + active zone", 4: "4 reduced model"}
METRICS = ["ripple_count", "wavelength_m", "amplitude_m", "drift_m_per_rotation"]


def load(out, level):
    text = open(f"{out}/level{level}.run.txt").read()
    m = re.search(r"([0-9.eE+-]+) s wall per pass", text) or re.search(
        r"([0-9.eE+-]+) s per pass", text
    )
    wall = float(m.group(1)) if m else float("nan")
    m = pd.read_parquet(f"{out}/level{level}/analysis/metrics.parquet")
    late = m[m["rotation"] >= m["rotation"].max() / 2]
    pat = late[late["pattern"]]
    means = {k: (pat[k].mean() if len(pat) else None) for k in METRICS}
    return wall, len(m), len(pat), len(late), means


def fmt(v):
    return "" if v is None or v != v else f"{v:.6g}"


def main():
    out = sys.argv[1]
    levels = [int(x) for x in sys.argv[2:]]
    rows = {lv: load(out, lv) for lv in levels}
    print(
        "level,wall_s_per_pass,passes,count_error,wavelength_error,"
        "amplitude_error,drift_error,count,wavelength_m,amplitude_m,"
        "drift_m_per_pass,notes"
    )
    prev = None
    for lv in levels:
        wall, passes, npat, nlate, s = rows[lv]
        notes = [f"pattern in {npat} of the last {nlate} passes"]
        if prev is None:
            errs = ["", "", "", ""]
            notes.append("reference")
        else:
            p = rows[prev][4]

            def d(k):
                a, b, w = s[k], p[k], p["wavelength_m"]
                return None if a is None or b is None or not w else abs(a - b) / w

            def r(k):
                a, b = s[k], p[k]
                return None if a is None or b is None or b == 0 else (a - b) / b

            errs = [fmt(r(METRICS[0])), fmt(r(METRICS[1])), fmt(r(METRICS[2])), fmt(d(METRICS[3]))]
            notes.append(f"errors vs level {prev}; speed-up {rows[prev][0] / wall:.2f}x")
        vals = [fmt(s[k]) for k in METRICS]
        print(",".join([NAMES.get(lv, str(lv)), f"{wall:.4g}", str(passes)] + errs + vals + ["; ".join(notes)]))
        prev = lv


main()
