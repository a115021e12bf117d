"""Checks of the measures the README's DEM results are read with
(scripts/dem_facts.py, scripts/dem_box_length.py), on synthetic beds whose
answer is known: a wavelength the box carries, a law a speed scan was built
to follow, a bed that grows or has stopped growing; and the scan figure's
labels on crowded points.

usage: python3 tests/dem_scripts.py      (numpy, pandas, matplotlib; CI runs it)

Each check builds the per-run dictionary that dem_box_length.load makes
from a session, from beds written here, and asserts what the script's
functions read off it. A failure names the check and what came out.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
import dem_box_length as box  # noqa: E402
from dem_facts import mode_limit, smooth, spectral_wavelength_m  # noqa: E402

G = 9.81
POINTS = 3000  # 2 mm spacing over 6 m, about a DEM session's profile


def beds(box_m, modes, passes=60, rms_growth_per_pass=0.0, seed=1):
    """Heights [pass, point] and x: a sum of sines, one per (wavelength m,
    amplitude m) in modes, each at a random phase per run, scaled by
    (1 + rms_growth_per_pass) ** pass, plus 0.2 mm of white texture."""
    rng = np.random.default_rng(seed)
    x = np.arange(POINTS) * box_m / POINTS
    h = np.zeros((passes, POINTS))
    for wavelength, amplitude in modes:
        h += amplitude * np.sin(2 * np.pi * x / wavelength + rng.uniform(0, 2 * np.pi))
    h *= ((1 + rms_growth_per_pass) ** np.arange(passes))[:, None]
    h += 0.0002 * rng.standard_normal(h.shape)
    return h - h.mean(axis=1, keepdims=True), x


def run(box_m, speed, modes, wheel_g=5.0, **kw):
    """The fields of dem_box_length.load that its measures read."""
    h, x = beds(box_m, modes, **kw)
    s = smooth(h, x)
    amp = box.amplitude_spectrum(s)
    return {"box_m": box_m, "speed_m_s": speed, "v2g_m": speed ** 2 / G, "wheel_g": wheel_g,
            "seed": 1, "froude": speed ** 2, "rms_mm": 1000 * s.std(axis=1),
            "spectral_m": spectral_wavelength_m(s, x), "amp_mm": 1000 * amp,
            "top": mode_limit(box_m, amp.shape[1])}


def close(a, b, tol, what):
    if not abs(a - b) <= tol:
        sys.exit(f"FAILED: {what}: {a!r}, expected {b!r} within {tol!r}")


def check(cond, what):
    if not cond:
        sys.exit(f"FAILED: {what}")


def the_strongest_long_mode_and_its_amplitude_are_read_off_the_spectrum():
    # 1.2 m (n = 5) at 10 mm beside 0.86 m (n = 7) at 8 mm and grain-scale
    # ripples of 0.2 m at 12 mm, which are shorter than LONG_M and so are
    # not the long undulation, however strong.
    r = run(6.0, 3.0, [(1.2, 0.010), (6.0 / 7, 0.008), (0.2, 0.012)])
    lam, amp, lo, hi = box.long_modes(r, 0, 59)
    close(lam, 1.2, 1e-9, "strongest long wavelength")
    # The 40 mm running mean keeps 99 % of a 1.2 m sine.
    close(amp, 10.0, 0.2, "its amplitude (mm)")
    # 8 mm is 80 % of 10 mm: within CLOSE (70 %), so 0.86 m is close behind.
    close(lo, 6.0 / 7, 1e-9, "shortest mode close behind")
    close(hi, 1.2, 1e-9, "longest mode close behind")
    top3 = [round(w, 3) for w, _ in box.strongest(r, 0, 59)]
    check(top3 == [0.2, 1.2, 0.857], f"three strongest modes {top3}")
    # The centroid lies between the two long modes, nearer the stronger.
    c = box.centroid_m(r, 0, 59)
    check(6.0 / 7 < c < 1.2 and c > (6.0 / 7 + 1.2) / 2 - 0.05, f"centroid {c}")


def a_scan_built_on_v2g_fits_v2g_and_one_built_on_v_fits_v():
    # Speeds chosen so that lambda = 1.5 v^2/g lands on the 6 m box's modes
    # L / n (n = 10, 6, 4, 3): the v^2/g fit must come out exact, p = 2.
    modes_m = [0.6, 1.0, 1.5, 2.0]
    runs = [run(6.0, float(np.sqrt(m / 1.5 * G)), [(m, 0.01)], seed=i) for i, m in enumerate(modes_m)]
    fits = box.law_fits(runs, 0, 59)
    close(fits["p"], 2.0, 1e-6, "exponent of a v^2/g scan")
    close(fits["a"], 1.5, 1e-6, "lambda / (v^2/g)")
    close(fits["a_rel"], 0.0, 1e-9, "v^2/g residual")
    check(fits["b_rel"] > 0.1, f"lambda ~ v must not fit a v^2/g scan: {fits['b_rel']}")
    # lambda = 0.4 s x v on the same modes: p = 1, the v fit exact.
    runs = [run(6.0, m / 0.4, [(m, 0.01)], seed=i) for i, m in enumerate(modes_m)]
    fits = box.law_fits(runs, 0, 59)
    close(fits["p"], 1.0, 1e-6, "exponent of a lambda ~ v scan")
    close(fits["b"], 0.4, 1e-6, "lambda / v (s)")
    close(fits["b_rel"], 0.0, 1e-9, "lambda ~ v residual")
    check(fits["a_rel"] > 0.1, f"v^2/g must not fit a lambda ~ v scan: {fits['a_rel']}")
    # The collapse with one wheel is the same fit: q = p / 2 - 1.
    collapse = box.froude_fit(runs, 0, 59)
    close(collapse["q"], -0.5, 1e-6, "Fr exponent of a lambda ~ v scan")


def the_laws_are_fitted_to_the_lightest_wheel_in_the_longest_box_only():
    light = [run(6.0, m / 0.4, [(m, 0.01)], seed=i) for i, m in enumerate([0.6, 1.0, 1.5])]
    # A heavy wheel and a short box with wavelengths off the light wheel's
    # law: they must not move the fit.
    others = [run(6.0, 2.5, [(3.0, 0.02)], wheel_g=12.5), run(3.0, 3.0, [(0.3, 0.02)], seed=7)]
    fits = box.law_fits(light + others, 0, 59)
    close(fits["b"], 0.4, 1e-6, "lambda / v with other wheels and boxes present")
    check(fits["speeds"] == sorted(r["speed_m_s"] for r in light), f"speeds fitted {fits['speeds']}")
    check(box.law_fits(light[:1] + others, 0, 59) is None, "one light speed cannot make a law")


def a_growing_bed_reads_growth_and_a_saturated_one_none():
    growing = run(6.0, 2.0, [(0.86, 0.005)], passes=160, rms_growth_per_pass=0.003)
    flat = run(6.0, 2.0, [(0.86, 0.005)], passes=160)
    g = box.rms_growth(growing, 110, 159)
    # 100 passes at 0.3 % a pass: 1.003^100 - 1 = 35 %, less a little for
    # the constant texture.
    close(g, 1.003 ** 100 - 1, 0.03, "rms growth of a growing bed")
    close(box.rms_growth(flat, 110, 159), 0.0, 0.02, "rms growth of a saturated bed")
    check(box.rms_growth(flat, 50, 99) is None, "no window 100 passes before pass 50")
    check(box.covers(flat, 159) and not box.covers(flat, 160), "covers")


def labels_of_crowded_points_neither_overlap_nor_leave_the_axes():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 10)
    # Five runs at nearly one point (seeds, or two speeds on one mode), one
    # at the right edge and one at the top edge.
    labels = [(3 + 0.01 * k, 5 + 0.02 * k, f"2.5 m/s, 12.5 g, seed {k}", "left") for k in range(5)]
    labels += [(9.9, 2.0, "3.5 m/s, 5 g, seed 1", "left"), (5.0, 9.95, "2 m/s, 5 g, seed 1", "left")]
    ax.plot([l[0] for l in labels], [l[1] for l in labels], "o")
    fig.tight_layout()
    boxes = box.place_labels(ax, labels)
    frame = ax.get_window_extent()
    for i, a in enumerate(boxes):
        check(frame.x0 <= a[0] and a[2] <= frame.x1 and frame.y0 <= a[1] and a[3] <= frame.y1,
              f"label {labels[i][2]!r} leaves the axes: {a} against {frame.bounds}")
        for j, b in enumerate(boxes[:i]):
            apart = a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1]
            check(apart, f"labels {labels[i][2]!r} and {labels[j][2]!r} overlap")
    # With more labels than the axes hold, every label is still placed.
    many = [(5.0, 5.0, f"run {k}", "left") for k in range(40)]
    check(len(box.place_labels(ax, many)) == 40, "every label placed when they cannot all clear")
    plt.close(fig)


CHECKS = [
    the_strongest_long_mode_and_its_amplitude_are_read_off_the_spectrum,
    a_scan_built_on_v2g_fits_v2g_and_one_built_on_v_fits_v,
    the_laws_are_fitted_to_the_lightest_wheel_in_the_longest_box_only,
    a_growing_bed_reads_growth_and_a_saturated_one_none,
    labels_of_crowded_points_neither_overlap_nor_leave_the_axes,
]


def main():
    checks = CHECKS
    for c in checks:
        c()
        print(f"ok  {c.__name__}")
    print(f"{len(checks)} checks passed")


if __name__ == "__main__":
    main()
