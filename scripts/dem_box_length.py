"""Is the DEM's long undulation the bed's or the box's? (issue 6)

usage: python3 scripts/dem_box_length.py OUT... [--window N] [--passes A B]
                                         [--figure OUT.png]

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

With --figure (matplotlib) it draws the smoothed rms against pass, box by
box, and the mean power spectral density (a mode's variance over the mode
spacing 1/L, which reads the same in both boxes for power spread over a
band) against wavelength over passes A..B (default: the last N passes
every session has), with v^2/g marked.
Needs pandas, numpy and pyarrow; no `washboard analyze` needed.
"""
import sys

import numpy as np

from dem_facts import bed, closed_sessions, describe, mode_limit, smooth, spectral_wavelength_m

G = 9.81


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
        "box_m": box,
        "v2g_m": d["speed_m_s"] ** 2 / G,
        "rms_mm": 1000 * s.std(axis=1),
        "spectral_m": spectral_wavelength_m(s, x),
        "amp_mm": 1000 * amp,
        "top": mode_limit(box, amp.shape[1]),
    }


def strongest(r, first, last, k=3):
    """The k strongest wavelengths (m) of the mean amplitude spectrum over
    passes first..last, with their amplitudes (mm)."""
    mean = r["amp_mm"][first: last + 1].mean(axis=0)
    n = 1 + np.argsort(mean[1: r["top"] + 1])[::-1][:k]
    return [(r["box_m"] / m, mean[m]) for m in n]


def main(argv):
    window, figure, passes, outs = 50, None, None, []
    it = iter(argv)
    for a in it:
        if a == "--window":
            window = int(next(it))
        elif a == "--figure":
            figure = next(it)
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
        print(f"\n{r['session']}: box {r['box_m']:g} m, {r['speed_m_s']:g} m/s, seed {r['seed']}, "
              f"{n} passes, v^2/g = {r['v2g_m']:.3f} m")
        print(f"{'passes':>9} {'rms mm':>7} {'spec m':>7} {'/(v2/g)':>8}   strongest modes of the mean spectrum")
        for first in range(0, n - window + 1, window):
            last = first + window - 1
            spec = float(np.median(r["spectral_m"][first: last + 1]))
            modes = ", ".join(f"{w:.2f} m ({w / r['v2g_m']:.2f}) {a:.1f} mm"
                              for w, a in strongest(r, first, last))
            print(f"{first:>4}-{last:<4} {np.median(r['rms_mm'][first: last + 1]):7.2f} "
                  f"{spec:7.2f} {spec / r['v2g_m']:8.2f}   {modes}")
    if figure:
        common = min(len(r["rms_mm"]) for r in results)
        a, b = passes if passes else (max(0, common - window), common - 1)
        draw(figure, results, a, b)


def draw(figure, results, first, last):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_t, ax_s) = plt.subplots(2, 1, figsize=(8, 9))
    for i, r in enumerate(sorted(results, key=lambda r: (r["box_m"], r["speed_m_s"]))):
        label = f"{r['box_m']:g} m box, {r['speed_m_s']:g} m/s, seed {r['seed']}"
        rms = r["rms_mm"]
        run = np.array([np.median(rms[max(0, k - 4): k + 5]) for k in range(len(rms))])
        ax_t.plot(np.arange(len(rms)), run, color=f"C{i}", lw=1.2, label=label)
        # Power per unit wavenumber (variance a^2/2 of a mode over the
        # mode spacing 1/L), so that a bed whose power is spread over a band
        # reads the same in both boxes, where a mode's amplitude would not:
        # the 6 m box has twice the modes in any band.
        psd = (r["amp_mm"][first: last + 1] ** 2 / 2).mean(axis=0) * r["box_m"]
        n = np.arange(1, r["top"] + 1)
        ax_s.plot(r["box_m"] / n, psd[1: r["top"] + 1], "o-", color=f"C{i}", ms=4, lw=1,
                  label=f"{label}, passes {first}-{last}")
    v2g = {r["v2g_m"] for r in results}
    for L in sorted(v2g):
        ax_s.axvline(L, color="0.5", ls="--", lw=1)
        ax_s.annotate(f"v\u00b2/g = {L:.2f} m", (L, 0.98), xycoords=("data", "axes fraction"),
                      rotation=90, va="top", ha="right", fontsize=8, color="0.3")
    ax_t.axvspan(first, last, color="0.9", zorder=0, label="passes of the spectrum")
    ax_t.set_xlabel("pass")
    ax_t.set_ylabel("bed rms, 40 mm smoothed (mm), 9-pass running median")
    ax_t.set_title("growth, box by box", fontsize=10)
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
    fig.suptitle(f"DEM, {g['grain_mm']:g} mm grains, 5 g wheel: the long undulation in two box lengths")
    fig.tight_layout()
    fig.savefig(figure, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1:])
