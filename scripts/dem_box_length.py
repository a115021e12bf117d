"""Is the DEM's long undulation the bed's or the box's?

usage: python3 scripts/dem_box_length.py OUT... [--window N] [--passes A B]
                                         [--figure OUT.png] [--scan-figure OUT.png]

Each OUT is a `washboard sweep` directory (OUT/runs/*/session, closed:
complete or recovered) of the coarse table scene at one speed in boxes of
different lengths: sweeps/dem-saturation.toml (3 m) and
sweeps/dem-box-length.toml (6 m), for example. At 3.0 m/s the 3 m box grows
two mounds 1.5 m apart (1.64 v^2/g); a periodic box of length L carries only
the wavelengths L / n, and 1.5 m is the 3 m box's n = 2, so one box cannot
tell a wavelength of the bed from one the box imposes. A second box that
allows neighbouring wavelengths (6 m: 2.0, 1.5, 1.2 m are n = 3, 4, 5) can.

Per session, on the 40 mm-smoothed bed of scripts/dem_facts.py, it prints
for every window of N passes (default 50) the median smoothed rms, the
median spectral wavelength (the box over the n with the most power), and
the three strongest wavelengths of the window's mean amplitude spectrum
(the amplitude of mode n is 2 |c_n| / points, in mm, so boxes of different
lengths compare), each also over v^2/g.

Then, over passes A..B (default: the last N passes every session has), it
prints each session's strongest long wavelength (the mode with the most
amplitude in the mean spectrum, 0.3 m and longer) over v^2/g, the modes
within 70 % of its amplitude ("close behind"), the centroid (the box over
the power-weighted mean n of those long modes, not held to L / n), the
median smoothed rms and its growth since the same window 100 passes
before (near 0 on a saturated bed), and the wheel's length-weighted flight
(scripts/dem_facts.py) with the wavelength over it: the paper's saturated
wheel flies crest to crest (lambda / flight near 1). The speed scan and
the heavy wheel (sweeps/dem-box-length-slow.toml and
sweeps/dem-box-length-heavy.toml) read off this table.
A session that ends before B is left out of that table, the fits and the
figure's right and lower panels, and named. Then, window by window over
every pass any run has, the lightest wheel's strongest long wavelength at
each speed and the law fitted to the speeds that reach the window (the
exponent of lambda ~ v^p and both fits' residuals): whether the law
drifts as the beds coarsen.

With --figure (matplotlib) it draws the smoothed rms against pass, box by
box, and the mean power spectral density (a mode's variance over the mode
spacing 1/L, which reads the same in both boxes for power spread over a
band) against wavelength over passes A..B, with v^2/g marked. With
--scan-figure it draws that strongest wavelength against v^2/g, session
by session, with the least-squares lines lambda = a v^2/g and lambda = b v
through the lightest wheel's runs, and below them the paper's collapse (p. 3:
lambda / (v^2/g) = f(Fr), Fr = (v^2/g) / sqrt(m / rho), m the wheel's
mass, rho the bed's 2D density, measured from the grains) with c Fr^q
fitted to the lightest wheel, and the rms over v^2/g against Fr beside the
grain texture's floor. The table prints Fr and the other wheels'
wavelengths that the fit predicts.
Needs pandas, numpy and pyarrow; no `washboard analyze` needed.
"""
import sys

import numpy as np

from dem_facts import (bed, closed_sessions, describe, flight_summary, flights, froude, mode_limit, smooth,
                       spectral_wavelength_m)

G = 9.81
# The long undulation, not the grain-scale ripples: wavelengths from here up.
LONG_M = 0.3
# A mode with this fraction of the strongest one's amplitude is "close behind".
CLOSE = 0.7
# The "rms growth" column compares a window with the one this many passes before.
GROWTH_LAG = 100


def amplitude_spectrum(s):
    """Amplitude (m) of modes n = 0.. of each pass's smoothed bed."""
    return 2 * np.abs(np.fft.rfft(s, axis=1)) / s.shape[1]


def load(session):
    d = describe(session)
    h, x = bed(session)
    s = smooth(h, x)
    box = len(x) * (x[1] - x[0])
    amp = amplitude_spectrum(s)
    return {
        **d,
        **froude(session),
        "box_m": box,
        "v2g_m": d["speed_m_s"] ** 2 / G,
        "rms_mm": 1000 * s.std(axis=1),
        "spectral_m": spectral_wavelength_m(s, x),
        "amp_mm": 1000 * amp,
        "top": mode_limit(box, amp.shape[1]),
        "flights": flights(session),
    }


def strongest(r, first, last, k=3):
    """The k strongest wavelengths (m) of the mean amplitude spectrum over
    passes first..last, with their amplitudes (mm)."""
    mean = r["amp_mm"][first: last + 1].mean(axis=0)
    n = 1 + np.argsort(mean[1: r["top"] + 1])[::-1][:k]
    return [(r["box_m"] / m, mean[m]) for m in n]


def long_modes(r, first, last):
    """The strongest wavelength (m) of LONG_M and longer in the mean
    amplitude spectrum over passes first..last, its amplitude (mm), and the
    shortest and longest wavelengths within CLOSE of that amplitude."""
    mean = r["amp_mm"][first: last + 1].mean(axis=0)
    n = np.arange(1, int(r["box_m"] / LONG_M) + 1)
    peak = n[np.argmax(mean[n])]
    close = n[mean[n] >= CLOSE * mean[peak]]
    return r["box_m"] / peak, mean[peak], r["box_m"] / close.max(), r["box_m"] / close.min()


def centroid_m(r, first, last):
    """The box over the power-weighted mean mode n of LONG_M and longer
    (mean power over passes first..last): a wavelength that is not held to
    the box's L / n, for telling two beds apart between two modes."""
    power = (r["amp_mm"][first: last + 1] ** 2).mean(axis=0)
    n = np.arange(1, int(r["box_m"] / LONG_M) + 1)
    return r["box_m"] / (np.sum(n * power[n]) / np.sum(power[n]))


def scan_runs(results):
    """(lightest wheel g, longest box m, runs): the speed scan the laws are
    fitted to, the lightest wheel's runs in the longest box; runs is None
    with fewer than two speeds."""
    light = min(r["wheel_g"] for r in results)
    longest = max(r["box_m"] for r in results)
    runs = [r for r in results if r["wheel_g"] == light and r["box_m"] == longest]
    return light, longest, runs if len({r["speed_m_s"] for r in runs}) >= 2 else None


def law_fits(results, first, last):
    """One-parameter least-squares fits of the strongest long wavelength of
    the lightest wheel's runs in the longest box, over passes first..last:
    lambda = a v^2/g and lambda = b v (b in m per m/s), each with its rms
    relative residual, and the exponent p of lambda ~ v^p (a straight line
    in log-log). None with fewer than two speeds."""
    light, longest, runs = scan_runs(results)
    if runs is None:
        return None
    lam = np.array([long_modes(r, first, last)[0] for r in runs])
    x = np.array([r["v2g_m"] for r in runs])
    v = np.array([r["speed_m_s"] for r in runs])
    a = np.sum(lam * x) / np.sum(x * x)
    b = np.sum(lam * v) / np.sum(v * v)
    rel = lambda fit: float(np.sqrt(np.mean((fit / lam - 1) ** 2)))
    p = np.polyfit(np.log(v), np.log(lam), 1)[0]
    return {"a": a, "a_rel": rel(a * x), "b": b, "b_rel": rel(b * v), "p": p,
            "speeds": sorted(v), "box_m": longest, "wheel_g": light}


def froude_fit(results, first, last):
    """The paper's collapse, lambda / (v^2/g) = f(Fr), fitted as c Fr^q to
    the strongest long wavelength of the lightest wheel's runs in the
    longest box over passes first..last (a straight line in log-log), with
    the rms relative residual; None with fewer than two speeds. With one
    wheel Fr goes as v^2, so this is the fit lambda ~ v^p again (q = p/2 -
    1) and tests nothing by itself: the other wheels, predicted and not
    fitted, are the test. If the collapse holds, a heavier wheel (smaller
    Fr at one speed) sits on the same curve."""
    light, longest, runs = scan_runs(results)
    if runs is None:
        return None
    fr = np.array([r["froude"] for r in runs])
    ratio = np.array([long_modes(r, first, last)[0] / r["v2g_m"] for r in runs])
    q, log_c = np.polyfit(np.log(fr), np.log(ratio), 1)
    c = float(np.exp(log_c))
    rel = float(np.sqrt(np.mean((c * fr ** q / ratio - 1) ** 2)))
    return {"c": c, "q": float(q), "rel": rel, "wheel_g": light, "box_m": longest,
            "froude": sorted(fr)}


def rms_growth(r, first, last):
    """How much the median smoothed rms over passes first..last exceeds
    that of the same window GROWTH_LAG passes earlier (a fraction), or
    None when the run has no such earlier window: a saturated bed reads
    near 0, a growing one above."""
    if first < GROWTH_LAG:
        return None
    now = np.median(r["rms_mm"][first: last + 1])
    before = np.median(r["rms_mm"][first - GROWTH_LAG: last + 1 - GROWTH_LAG])
    return float(now / before - 1)


def covers(r, last):
    """Whether run r has passes up to `last`."""
    return len(r["rms_mm"]) > last


def replicate(order, r):
    """How many runs before r in order share its box, wheel and speed (the
    seeds of one point): 0, 1, ..., for setting replicates side by side."""
    key = lambda q: (q["box_m"], q["wheel_g"], q["speed_m_s"])
    return [key(q) for q in order[: order.index(r)]].count(key(r))


def label(r):
    return f"{r['box_m']:g} m box, {r['speed_m_s']:g} m/s, {r['wheel_g']:g} g wheel, seed {r['seed']}"


def main(argv):
    window, figure, scan_figure, passes, outs = 50, None, None, None, []
    it = iter(argv)
    for a in it:
        if a == "--window":
            window = int(next(it))
        elif a == "--figure":
            figure = next(it)
        elif a == "--scan-figure":
            scan_figure = next(it)
        elif a == "--passes":
            passes = (int(next(it)), int(next(it)))
        elif a.startswith("-"):
            sys.exit(__doc__)
        else:
            outs.append(a)
    if not outs or window < 1:
        sys.exit(__doc__)
    results = [load(s) for s in closed_sessions(outs)]
    for r in results:
        n = len(r["rms_mm"])
        print(f"\n{r['session']}: {label(r)}, {n} passes, v^2/g = {r['v2g_m']:.3f} m")
        print(f"{'passes':>9} {'rms mm':>7} {'spec m':>7} {'/(v2/g)':>8}   strongest modes of the mean spectrum")
        for first in range(0, n - window + 1, window):
            last = first + window - 1
            spec = float(np.median(r["spectral_m"][first: last + 1]))
            modes = ", ".join(f"{w:.2f} m ({w / r['v2g_m']:.2f}) {a:.1f} mm"
                              for w, a in strongest(r, first, last))
            print(f"{first:>4}-{last:<4} {np.median(r['rms_mm'][first: last + 1]):7.2f} "
                  f"{spec:7.2f} {spec / r['v2g_m']:8.2f}   {modes}")
    common = min(len(r["rms_mm"]) for r in results)
    a, b = passes if passes else (max(0, common - window), common - 1)
    everything = results
    # Runs that end before the window are left out of it (and said so);
    # the per-window tables above and the figure's left panel keep them.
    short = [r for r in results if not covers(r, b)]
    results = [r for r in results if covers(r, b)]
    if not results:
        sys.exit(f"--passes {a} {b}: every session ends before pass {b}")
    for r in short:
        print(f"\nleft out of passes {a}-{b}: {label(r)}, {len(r['rms_mm'])} passes")
    print(f"\nthe strongest wavelength of {LONG_M:g} m and longer, passes {a}-{b}"
          f" (close behind: modes within {CLOSE:.0%} of its amplitude)")
    print(f"{'session':<56} {'v2/g m':>6} {'Fr':>5} {'lambda m':>8} {'/(v2/g)':>7} {'amp mm':>6} "
          f"{'centroid m':>10} {'rms mm':>6} {'rms/(v2/g)':>10} {'rms growth':>10} {'flight m':>8} "
          f"{'lambda/flight':>13}   close behind")
    for r in results:
        lam, amp, lo, hi = long_modes(r, a, b)
        rms = np.median(r["rms_mm"][a: b + 1])
        growth = rms_growth(r, a, b)
        growth = f"{growth:+10.0%}" if growth is not None else f"{'-':>10}"
        flight = flight_summary(r["flights"], a, b)["flight_weighted_mm"] / 1000
        print(f"{label(r):<56} {r['v2g_m']:6.3f} {r['froude']:5.1f} {lam:8.2f} {lam / r['v2g_m']:7.2f} "
              f"{amp:6.1f} {centroid_m(r, a, b):10.2f} {rms:6.1f} {rms / 1000 / r['v2g_m']:10.4f}"
              f" {growth} {flight:8.2f} {lam / flight:13.2f}"
              f"   {lo:.2f}-{hi:.2f} m ({lo / r['v2g_m']:.2f}-{hi / r['v2g_m']:.2f})")
    rhos = sorted({round(float(r["rho_kg_m2"]), 2) for r in results})
    print("Fr = (v^2/g) / sqrt(m / rho): m the wheel's mass, rho the bed's 2D density "
          f"({', '.join(f'{x:.2f}' for x in rhos)} kg/m^2)")
    fits = law_fits(results, a, b)
    if fits:
        print(f"\n{fits['wheel_g']:g} g wheel, {fits['box_m']:g} m box, "
              f"{', '.join(f'{v:g}' for v in fits['speeds'])} m/s, passes {a}-{b}: "
              f"lambda = {fits['a']:.2f} v^2/g (rms relative residual {fits['a_rel']:.0%}); "
              f"lambda = {fits['b']:.3f} s x v ({fits['b_rel']:.0%}); "
              f"lambda ~ v^{fits['p']:.2f}")
    light, longest, runs = scan_runs(everything)
    if runs:
        # The law against pass: does the exponent drift as the beds coarsen?
        # A window is fitted to the speeds whose runs reach it.
        runs = sorted(runs, key=lambda r: r["speed_m_s"])
        print(f"\nthe {light:g} g wheel's strongest long wavelength in the {longest:g} m box, window by window:")
        print(f"{'passes':>9}  " + "  ".join(f"{r['speed_m_s']:>5g} m/s" for r in runs)
              + "   lambda ~ v^p   a v^2/g off by   b v off by")
        longest_run = max(len(r["rms_mm"]) for r in runs)
        for first in range(0, longest_run - window + 1, window):
            last = first + window - 1
            lams = "  ".join(f"{long_modes(r, first, last)[0]:7.2f} m" if covers(r, last) else f"{'-':>9}"
                             for r in runs)
            w = law_fits([r for r in runs if covers(r, last)], first, last)
            fit = f"{w['p']:10.2f}   {w['a_rel']:13.0%}   {w['b_rel']:10.0%}" if w else "   (one speed)"
            print(f"{first:>4}-{last:<4}  {lams}   {fit}")
    collapse = froude_fit(results, a, b)
    if collapse:
        print(f"the paper's collapse, fitted to those runs: lambda / (v^2/g) = "
              f"{collapse['c']:.2f} Fr^{collapse['q']:.2f} (rms relative residual {collapse['rel']:.0%}, "
              f"Fr {collapse['froude'][0]:.1f}-{collapse['froude'][-1]:.1f}; with one wheel, the same "
              f"fit as lambda ~ v^p); predicted for the other wheels and boxes, the test "
              f"(the box's modes L / n lie 10-20 % apart here):")
        for r in results:
            if r["wheel_g"] == collapse["wheel_g"] and r["box_m"] == collapse["box_m"]:
                continue
            lam = long_modes(r, a, b)[0]
            pred = collapse["c"] * r["froude"] ** collapse["q"] * r["v2g_m"]
            cen = centroid_m(r, a, b)
            print(f"  {label(r):<56} Fr {r['froude']:5.1f}: predicted {pred:.2f} m, "
                  f"strongest {lam:.2f} m ({lam / pred - 1:+.0%}), centroid {cen:.2f} m "
                  f"({cen / pred - 1:+.0%})")
    if figure:
        draw(figure, results, a, b)
    if scan_figure:
        draw_scan(scan_figure, everything, a, b)


def draw(figure, results, first, last):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_t, ax_s) = plt.subplots(2, 1, figsize=(8, 9))
    for i, r in enumerate(sorted(results, key=lambda r: (r["box_m"], r["speed_m_s"]))):
        name = label(r)
        rms = r["rms_mm"]
        run = np.array([np.median(rms[max(0, k - 4): k + 5]) for k in range(len(rms))])
        ax_t.plot(np.arange(len(rms)), run, color=f"C{i}", lw=1.2, label=name)
        # Power per unit wavenumber (variance a^2/2 of a mode over the
        # mode spacing 1/L), so that a bed whose power is spread over a band
        # reads the same in both boxes, where a mode's amplitude would not:
        # the 6 m box has twice the modes in any band.
        psd = (r["amp_mm"][first: last + 1] ** 2 / 2).mean(axis=0) * r["box_m"]
        n = np.arange(1, r["top"] + 1)
        ax_s.plot(r["box_m"] / n, psd[1: r["top"] + 1], "o-", color=f"C{i}", ms=4, lw=1,
                  label=f"{name}, passes {first}-{last}")
    v2g = {r["v2g_m"] for r in results}
    for L in sorted(v2g):
        ax_s.axvline(L, color="0.5", ls="--", lw=1)
        # At the foot of the panel: the legend holds its top left, and the
        # spectra there are far above the floor.
        ax_s.annotate(f"v\u00b2/g = {L:.2f} m", (L, 0.02), xycoords=("data", "axes fraction"),
                      rotation=90, va="bottom", ha="right", fontsize=8, color="0.3")
    ax_t.axvspan(first, last, color="0.9", zorder=0, label="passes of the spectrum")
    ax_t.set_xlabel("pass")
    ax_t.set_ylabel("bed rms, 40 mm smoothed (mm), 9-pass running median")
    ax_t.set_title("growth, run by run", fontsize=10)
    ax_t.legend(fontsize=8)
    ax_s.set_xscale("log")
    ax_s.set_yscale("log")
    longest = max(r["box_m"] for r in results)
    ticks = [t for t in (0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 6.0, 12.0) if t <= longest * 1.01]
    ax_s.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax_s.minorticks_off()
    ax_s.set_xlim(0.1, longest * 1.1)
    ax_s.set_xlabel("wavelength (m): box / n, the only ones a periodic box carries")
    ax_s.set_ylabel("power spectral density (mm\u00b2 m)")
    ax_s.set_title("spectrum of the smoothed bed (mean power over the passes)", fontsize=10)
    ax_s.legend(fontsize=8)
    for ax in (ax_t, ax_s):
        ax.grid(alpha=0.3, which="both")
    g = results[0]
    boxes = sorted({r["box_m"] for r in results})
    where = (f"in the {boxes[0]:g} m box" if len(boxes) == 1
             else "in boxes of " + ", ".join(f"{b:g}" for b in boxes) + " m")
    fig.suptitle(f"DEM, {g['grain_mm']:g} mm grains: the long undulation {where}")
    fig.tight_layout()
    fig.savefig(figure, dpi=110)


def draw_scan(figure, results, first, last):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ((ax_t, ax), (ax_f, ax_a)) = plt.subplots(2, 2, figsize=(13, 11))
    boxes = sorted({r["box_m"] for r in results})
    wheels = sorted({r["wheel_g"] for r in results})
    # Left: the strongest long wavelength window by window, since the
    # undulation coarsens and two runs compare only at a like stage.
    step = 25
    order = sorted(results, key=lambda r: (r["box_m"], r["wheel_g"], r["speed_m_s"]))
    for i, r in enumerate(order):
        n = len(r["rms_mm"])
        mids, lams = [], []
        for w0 in range(0, n - step + 1, step):
            mids.append(w0 + step / 2)
            lams.append(long_modes(r, w0, w0 + step - 1)[0])
        ax_t.plot(mids, lams, marker="o", color=f"C{i}", ms=4, lw=1,
                  ls="-" if r["wheel_g"] == wheels[0] else "--",
                  label=label(r))
    ax_t.axvspan(first, last, color="0.9", zorder=0, label="passes on the right")
    # Room above the lines for the legend.
    top = max(long_modes(r, w0, w0 + step - 1)[0] for r in order
              for w0 in range(0, len(r["rms_mm"]) - step + 1, step))
    ax_t.set_ylim(LONG_M, 1.35 * top)
    ax_t.set_xlabel(f"pass ({step}-pass windows)")
    ax_t.set_ylabel("strongest wavelength \u2265 0.3 m (m)")
    ax_t.set_title("the undulation's wavelength as it grows", fontsize=10)
    ax_t.grid(alpha=0.3)
    ax_t.legend(fontsize=7)
    markers = "osD^v"
    window = [r for r in order if covers(r, last)]
    scan_labels = []
    for i, r in enumerate(order):
        if not covers(r, last):
            continue
        lam, amp, lo, hi = long_modes(r, first, last)
        colour = f"C{i}"
        heavy = wheels.index(r["wheel_g"])
        # The boxes side by side at one speed, the longest box's labels to
        # the right and the others' to the left, so they do not overlap.
        longest = boxes.index(r["box_m"]) == len(boxes) - 1
        # Seeds of one point side by side (place_labels keeps their labels apart).
        k = replicate(order, r)
        x = r["v2g_m"] + 0.012 * (boxes.index(r["box_m"]) - (len(boxes) - 1) / 2) + 0.015 * k
        ax.errorbar(x, lam, yerr=[[lam - lo], [hi - lam]], fmt=markers[heavy % 5],
                    color=colour, ms=8, capsize=4, mfc=colour if heavy == 0 else "white",
                    mew=1.5)
        scan_labels.append((x, lam, f"{r['speed_m_s']:g} m/s, seed {r['seed']}, {amp:.0f} mm",
                            "left" if longest else "right"))
    # Colours are the runs of the left panel; markers the wheels.
    for j, w in enumerate(wheels):
        ax.plot([], [], markers[j % 5], color="0.3", mfc="0.3" if j == 0 else "white",
                label=f"{w:g} g wheel")
    # The two laws, fitted to the light wheel's runs in the longest box.
    fits = law_fits(window, first, last)
    if fits:
        xs = np.linspace(0.02, 1.2 * max(r["v2g_m"] for r in window), 100)
        ax.plot(xs, fits["a"] * xs, "k--", lw=1,
                label=f"\u03bb = {fits['a']:.2f} v\u00b2/g (rms {fits['a_rel']:.0%})")
        ax.plot(xs, fits["b"] * np.sqrt(xs * G), "k:", lw=1,
                label=f"\u03bb = {fits['b']:.2f} s \u00d7 v (rms {fits['b_rel']:.0%}); "
                      f"fitted power v^{fits['p']:.2f}")
    ax.set_xlim(0, 1.2 * max(r["v2g_m"] for r in window))
    ax.set_ylim(0, 1.3 * max(long_modes(r, first, last)[3] for r in window))
    ax.set_xlabel("v\u00b2/g (m)")
    ax.set_ylabel("strongest wavelength \u2265 0.3 m (m); bars: modes within 70 %")
    ax.set_title(f"against v\u00b2/g, passes {first}-{last} (a box of length L carries "
                 f"only L / n)", fontsize=10)
    fig.suptitle(f"DEM, {results[0]['grain_mm']:g} mm grains, active zone: the long undulation's "
                 f"wavelength")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    froude_labels = draw_froude(ax_f, ax_a, order, wheels, first, last)
    fig.tight_layout()
    # Labels go on last, where the axes' final sizes tell what overlaps.
    place_labels(ax, scan_labels)
    for a_, labels in froude_labels.items():
        place_labels(a_, labels)
    fig.savefig(figure, dpi=110)


def place_labels(ax, labels, fontsize=8):
    """Annotate each point (x, y, text, ha) beside it, moving a label up or
    down, a line at a time, until its box clears the labels placed before
    it and every point and stays inside the axes: runs that share a mode,
    or nearly a Froude number, sit close together. Where no slot within
    eight lines is clear, the one with the fewest overlaps is taken. Box
    sizes are estimated from the text's length. Returns the boxes placed
    (display pixels: x0, y0, x1, y1), in the order of `labels`."""
    px = ax.figure.dpi / 72
    line = 1.25 * fontsize * px
    # A box a little shorter than a line, so that labels one line apart
    # do not count as overlapping by rounding.
    height = 0.95 * line
    points = [ax.transData.transform((x, y)) for x, y, _, _ in labels]
    frame = ax.get_window_extent()
    placed = [None] * len(labels)

    def overlaps(box):
        x0, y0, x1, y1 = box
        n = sum(x0 < b[2] and b[0] < x1 and y0 < b[3] and b[1] < y1 for b in placed if b)
        n += sum(x0 - 5 < u < x1 + 5 and y0 - 5 < v < y1 + 5 for u, v in points)
        # Outside the axes counts as an overlap.
        return n + (y0 < frame.y0) + (y1 > frame.y1)

    order = sorted(range(len(labels)), key=lambda i: (points[i][0], -points[i][1]))
    for i in order:
        x, y, text, ha = labels[i]
        u, v = points[i]
        width = 0.58 * fontsize * px * len(text)
        gap = 7 * px
        x0 = u + gap if ha == "left" else u - gap - width
        # A label that would leave the axes goes to the point's other side.
        if x0 + width > frame.x1:
            x0 = u - gap - width
        elif x0 < frame.x0:
            x0 = u + gap
        slots = []
        for step in [0, -1, 1, -2, 2, -3, 3, -4, 4, -5, 5, -6, 6, -7, 7, -8, 8]:
            dy = -0.4 * line + step * line
            box = (x0, v + dy, x0 + width, v + dy + height)
            slots.append((overlaps(box), abs(step), step, dy, box))
            if slots[-1][0] == 0:
                break
        _, _, step, dy, box = min(slots)
        placed[i] = box
        # A label moved off its point's line is tied to it by a thin line.
        leader = dict(arrowstyle="-", lw=0.6, color="0.5", shrinkA=0, shrinkB=4) if step else None
        ax.annotate(text, (x, y), fontsize=fontsize, xytext=((x0 - u) / px, dy / px),
                    textcoords="offset points", ha="left", va="bottom", arrowprops=leader)
    return placed


def draw_froude(ax_f, ax_a, order, wheels, first, last):
    """The paper's collapse: lambda / (v^2/g) and the rms over v^2/g
    against Fr, run by run (the colours and markers of the panels above),
    with the fit of froude_fit through the light wheel's runs. Returns the
    points' labels by axes, for place_labels once the figure is laid out."""
    markers = "osD^v"
    labels = {ax_f: [], ax_a: []}
    for i, r in enumerate(order):
        if not covers(r, last):
            continue
        lam, amp, lo, hi = long_modes(r, first, last)
        heavy = wheels.index(r["wheel_g"])
        style = dict(fmt=markers[heavy % 5], color=f"C{i}", ms=8, capsize=4, mew=1.5,
                     mfc=f"C{i}" if heavy == 0 else "white")
        L = r["v2g_m"]
        k = replicate(order, r)
        fr = r["froude"] + 0.4 * k
        ax_f.errorbar(fr, lam / L, yerr=[[(lam - lo) / L], [(hi - lam) / L]], **style)
        rms = r["rms_mm"][first: last + 1] / 1000 / L
        med = float(np.median(rms))
        ax_a.errorbar(fr, med, yerr=[[med - rms.min()], [rms.max() - med]], **style)
        for a_, y in ((ax_f, lam / L), (ax_a, med)):
            labels[a_].append((fr, y, f"{r['speed_m_s']:g} m/s, {r['wheel_g']:g} g, seed {r['seed']}",
                               "left"))
    # The colours are the runs of the top left panel; the runs that end
    # before the window are drawn only there.
    order = [r for r in order if covers(r, last)]
    collapse = froude_fit(order, first, last)
    fr_max = 1.2 * max(r["froude"] for r in order)
    if collapse:
        xs = np.linspace(0.5 * min(r["froude"] for r in order), fr_max, 100)
        ax_f.plot(xs, collapse["c"] * xs ** collapse["q"], "k-.", lw=1,
                  label=f"{collapse['c']:.2f} Fr^{collapse['q']:.2f}, fitted to the "
                        f"{collapse['wheel_g']:g} g wheel (rms {collapse['rel']:.0%})")
        fits = law_fits(order, first, last)
        ax_f.axhline(fits["a"], color="k", ls="--", lw=1,
                     label=f"λ = {fits['a']:.2f} v²/g: no dependence on Fr")
        ax_f.legend(fontsize=8, loc="upper right")
    # The smoothed rms has a floor that is not ripples: the grain texture
    # of a bed that has not grown, the same at every speed. Over v^2/g it
    # falls as 1/Fr along the light wheel's runs (L1 fixed), so a low Fr
    # reads high here without any more ripple.
    light = [r for r in order if r["wheel_g"] == wheels[0]]
    floor_mm = float(np.median([r["rms_mm"][:3] for r in light]))
    l1 = float(np.median([r["l1_m"] for r in light]))
    xs = np.linspace(0.5 * min(r["froude"] for r in order), fr_max, 100)
    ax_a.plot(xs, floor_mm / 1000 / (xs * l1), color="0.5", ls=":", lw=1.2,
              label=f"the {wheels[0]:g} g wheel's first passes, {floor_mm:.1f} mm, over its "
                    f"v²/g: grain texture, not ripples")
    ax_a.legend(fontsize=8, loc="upper right")
    ax_f.set_ylim(0, 1.3 * max(long_modes(r, first, last)[3] / r["v2g_m"] for r in order))
    ax_f.set_ylabel("strongest wavelength / (v²/g)")
    ax_f.set_title(f"the paper's collapse λ/(v²/g) = f(Fr), passes {first}-{last}", fontsize=10)
    ax_a.set_ylim(0, 1.3 * max(float(np.max(r["rms_mm"][first: last + 1])) / 1000 / r["v2g_m"]
                               for r in order))
    ax_a.set_ylabel("bed rms (40 mm smoothed) / (v²/g); bars: range over the passes")
    ax_a.set_title(f"and the amplitude's, A/(v²/g) = f(Fr), read as the rms, passes "
                   f"{first}-{last}", fontsize=10)
    for a_ in (ax_f, ax_a):
        a_.set_xlim(0, fr_max)
        a_.set_xlabel("Fr = (v²/g) / √(m/ρ): m the wheel's mass, ρ the bed's 2D density")
        a_.grid(alpha=0.3)
    return labels


if __name__ == "__main__":
    main(sys.argv[1:])
