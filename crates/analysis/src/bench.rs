//! Benchmark and failure map on the synthetic generator (not a test:
//! nothing here asserts; `examples/bench.rs` prints the tables).
//!
//! [`run`] measures, for every method, the time per rotation and the error
//! against truth, with the time ratio against a baseline measured in the
//! same run (one planned forward real FFT of the same length) and, where a
//! Cramer-Rao bound applies, the error ratio against `sqrt(CRB)`.
//! [`failure_map`] sweeps noise, spacing jitter, patch size and harmonic
//! content and reports each method's error against its tolerance.

use crate::bounds::{crb_shift_var_sinusoid_m2, crb_wavenumber_var, noise_sigma_for_snr_per_bin};
use crate::synthetic::{
    MeasuredBed, RippleConfig, SessionConfig, Shape, SplitMix64, generate_measured_bed,
    generate_rotation, generate_session,
};
use crate::{
    AnalysisParams, PatternBackground, PeakEstimator, Profile, RotationAnalyzer, SubsampleMethod,
    analyze_session, drift_tracking,
};
use realfft::RealFftPlanner;
use std::f64::consts::PI;
use std::hint::black_box;
use std::time::Instant;

/// Benchmark settings.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchConfig {
    /// Samples per rotation. Default 4096.
    pub n_samples: usize,
    /// Rotations timed per method. Default 400.
    pub timing_rotations: usize,
    /// Noise realisations per error estimate. Default 200.
    pub trials: usize,
    /// Seed. Default 1.
    pub seed: u64,
}

impl Default for BenchConfig {
    fn default() -> Self {
        Self {
            n_samples: 4096,
            timing_rotations: 400,
            trials: 200,
            seed: 1,
        }
    }
}

/// One method's cost and accuracy.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchRow {
    /// What is estimated.
    pub metric: &'static str,
    /// How.
    pub method: &'static str,
    /// `fast` or `robust`, or `baseline`.
    pub class: &'static str,
    /// Mean wall time per rotation, microseconds.
    pub time_per_rotation_us: f64,
    /// Time over the baseline's time.
    pub time_ratio: f64,
    /// RMS error against truth (NaN when not applicable, e.g. the baseline).
    pub rms_error: f64,
    /// Unit of `rms_error`.
    pub error_unit: &'static str,
    /// `rms_error / sqrt(CRB)` where a bound applies.
    pub crb_ratio: Option<f64>,
    /// The test case the error was measured on.
    pub case: &'static str,
}

fn time_us(reps: usize, mut f: impl FnMut(usize)) -> f64 {
    // one warm-up pass so plans and buffers exist
    f(0);
    let t = Instant::now();
    for i in 0..reps {
        f(i);
    }
    t.elapsed().as_secs_f64() * 1e6 / reps.max(1) as f64
}

fn sinusoid(n: usize, k: f64, snr_db: f64, phase_m: f64) -> RippleConfig {
    RippleConfig {
        n_samples: n,
        circumference_m: PI,
        shape: Shape::Sinusoid {
            harmonics: [0.0; 4],
        },
        wavenumber: k,
        amplitude_m: 0.003,
        phase_m,
        noise_sigma_m: noise_sigma_for_snr_per_bin(0.003, n, snr_db),
        tilt_m: 0.002,
        tilt2_m: 0.0005,
        ..RippleConfig::default()
    }
}

fn washboard(n: usize) -> RippleConfig {
    RippleConfig {
        n_samples: n,
        spacing_jitter: 0.05,
        amplitude_spread: 0.15,
        noise_sigma_m: 0.0003,
        ..RippleConfig::default()
    }
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt()
}

/// RMS wavenumber error over the detected ones of `trials` noisy
/// sinusoids, `sqrt(CRB)`, and the fraction not detected as a pattern.
fn wavenumber_errors(
    n: usize,
    k: f64,
    snr_db: f64,
    est: PeakEstimator,
    trials: usize,
    seed: u64,
) -> (f64, f64, f64) {
    let cfg = sinusoid(n, k, snr_db, 0.05);
    let params = AnalysisParams {
        peak_estimator: est,
        crest_methods: false,
        ..AnalysisParams::default()
    };
    let mut an = RotationAnalyzer::new();
    let mut rng = SplitMix64::new(seed);
    let mut missed = 0usize;
    let errs: Vec<f64> = (0..trials)
        .filter_map(|_| {
            let (h, _) = generate_rotation(&cfg, rng.next_u64());
            let e = an
                .analyze(&Profile::new(&h, PI), &params)
                .fft_wavenumber
                .map(|e| e - k);
            missed += usize::from(e.is_none());
            e
        })
        .collect();
    let crb = crb_wavenumber_var(cfg.amplitude_m, cfg.noise_sigma_m, n).sqrt();
    (rms(&errs), crb, missed as f64 / trials.max(1) as f64)
}

fn drift_errors(
    n: usize,
    snr_db: f64,
    method: SubsampleMethod,
    trials: usize,
    seed: u64,
) -> (f64, f64) {
    let k = 20.0;
    let d = 0.37 * PI / n as f64 + 0.002;
    let a_cfg = sinusoid(n, k, snr_db, 0.05);
    let b_cfg = sinusoid(n, k, snr_db, 0.05 + d);
    let params = AnalysisParams {
        drift_subsample: method,
        ..AnalysisParams::default()
    };
    let mut an = RotationAnalyzer::new();
    let mut rng = SplitMix64::new(seed);
    let errs: Vec<f64> = (0..trials)
        .map(|_| {
            let (a, _) = generate_rotation(&a_cfg, rng.next_u64());
            let (b, _) = generate_rotation(&b_cfg, rng.next_u64());
            an.drift_xcorr(
                &Profile::new(&a, PI),
                &Profile::new(&b, PI),
                PI / k,
                &params,
            )
            .map_or(PI / k, |e| e - d)
        })
        .collect();
    (
        rms(&errs),
        crb_shift_var_sinusoid_m2(a_cfg.amplitude_m, a_cfg.noise_sigma_m, k, n, PI).sqrt(),
    )
}

/// Time and error of every method.
pub fn run(cfg: &BenchConfig) -> Vec<BenchRow> {
    let n = cfg.n_samples.max(64);
    let reps = cfg.timing_rotations.max(1);
    let trials = cfg.trials.max(2);
    let mut rows = Vec::new();
    let wb = washboard(n);
    let profiles: Vec<Vec<f64>> = (0..16)
        .map(|i| generate_rotation(&wb, cfg.seed + i).0)
        .collect();
    let truths: Vec<_> = (0..16)
        .map(|i| generate_rotation(&wb, cfg.seed + i).1)
        .collect();

    // Baseline: one planned forward real FFT.
    let mut planner = RealFftPlanner::<f64>::new();
    let r2c = planner.plan_fft_forward(n);
    let mut inp = r2c.make_input_vec();
    let mut out = r2c.make_output_vec();
    let mut scr = r2c.make_scratch_vec();
    let base_us = time_us(reps * 4, |i| {
        inp.copy_from_slice(&profiles[i % 16]);
        let _ = r2c.process_with_scratch(&mut inp, &mut out, &mut scr);
        black_box(&out);
    });
    let row = |metric, method, class, t: f64, err: f64, unit, crb: Option<f64>, case| BenchRow {
        metric,
        method,
        class,
        time_per_rotation_us: t,
        time_ratio: t / base_us,
        rms_error: err,
        error_unit: unit,
        crb_ratio: crb,
        case,
    };
    rows.push(row(
        "(baseline)",
        "real FFT, planned",
        "baseline",
        base_us,
        f64::NAN,
        "",
        None,
        "-",
    ));

    // Whole pipelines per rotation (session: metrics, drift, growth, CUSUM, coarsening).
    let sess = generate_session(&SessionConfig {
        ripple: wb.clone(),
        rotations: 64,
        drift_m_per_rotation: 0.0015,
        growth: None,
        merges: vec![],
        period_s: 1.6,
        seed: cfg.seed,
    });
    let input: Vec<(u32, Profile<'_>, f64)> = sess
        .iter()
        .map(|r| (r.rotation, Profile::new(&r.heights_m, PI), 1.6))
        .collect();
    for (method, class, crest) in [
        ("session pipeline, fast methods", "fast", false),
        ("session pipeline, all methods", "robust", true),
    ] {
        let p = AnalysisParams {
            crest_methods: crest,
            ..AnalysisParams::default()
        };
        let sessions = (reps / 64).max(2);
        let t = time_us(sessions, |_| {
            black_box(analyze_session(&input, &p));
        }) / 64.0;
        let res = analyze_session(&input, &p);
        let drift_err: Vec<f64> = res
            .rotations
            .iter()
            .skip(1)
            .filter_map(|r| r.drift_m_per_rotation)
            .map(|d| d - 0.0015)
            .collect();
        rows.push(row(
            "all metrics",
            method,
            class,
            t,
            rms(&drift_err),
            "m (drift)",
            None,
            "washboard 20, drift 1.5 mm",
        ));
    }

    // Wavenumber: three estimators (fast) and the crest count (robust).
    let k_true = 20.3;
    for (method, est) in [
        ("FFT + ML (Newton)", PeakEstimator::MaximumLikelihood),
        ("FFT + Quinn 2", PeakEstimator::Quinn2),
        ("FFT + Candan", PeakEstimator::Candan),
    ] {
        let p = AnalysisParams {
            peak_estimator: est,
            crest_methods: false,
            ..AnalysisParams::default()
        };
        let mut an = RotationAnalyzer::new();
        let t = time_us(reps, |i| {
            black_box(an.analyze(&Profile::new(&profiles[i % 16], PI), &p));
        });
        let (e, crb, _) = wavenumber_errors(n, k_true, 20.0, est, trials, cfg.seed);
        rows.push(row(
            "wavenumber",
            method,
            "fast",
            t,
            e,
            "cycles/C",
            Some(e / crb),
            "sinusoid k=20.3, 20 dB/bin",
        ));
    }
    let p_full = AnalysisParams::default();
    let mut an = RotationAnalyzer::new();
    let t_full = time_us(reps, |i| {
        black_box(an.analyze(&Profile::new(&profiles[i % 16], PI), &p_full));
    });
    let ms: Vec<_> = profiles
        .iter()
        .map(|h| an.analyze(&Profile::new(h, PI), &p_full))
        .collect();
    let count_err: Vec<f64> = ms
        .iter()
        .zip(&truths)
        .map(|(m, t)| f64::from(m.ripple_count.unwrap_or(0)) - f64::from(t.count))
        .collect();
    rows.push(row(
        "count",
        "crest detection (all metrics)",
        "robust",
        t_full,
        rms(&count_err),
        "ripples",
        None,
        "washboard 20, jitter 5%",
    ));
    let fft_count_err: Vec<f64> = ms
        .iter()
        .zip(&truths)
        .map(|(m, t)| m.fft_wavenumber.unwrap_or(0.0) - f64::from(t.count))
        .collect();
    let p_fast = AnalysisParams {
        crest_methods: false,
        ..AnalysisParams::default()
    };
    let t_fast = time_us(reps, |i| {
        black_box(an.analyze(&Profile::new(&profiles[i % 16], PI), &p_fast));
    });
    rows.push(row(
        "count",
        "FFT wavenumber as count",
        "fast",
        t_fast,
        rms(&fft_count_err),
        "ripples",
        None,
        "washboard 20, jitter 5%",
    ));

    // Amplitude.
    let amp_err: Vec<f64> = ms
        .iter()
        .zip(&truths)
        .map(|(m, t)| m.amplitude_m.unwrap_or(0.0) / t.amplitude_m - 1.0)
        .collect();
    let famp_err: Vec<f64> = ms
        .iter()
        .zip(&truths)
        .map(|(m, t)| m.fourier_amplitude_m.unwrap_or(0.0) / t.fourier_amplitude_m - 1.0)
        .collect();
    rows.push(row(
        "amplitude",
        "Fourier amplitude",
        "fast",
        t_fast,
        rms(&famp_err),
        "relative",
        None,
        "washboard 20",
    ));
    rows.push(row(
        "amplitude",
        "crest height (all metrics)",
        "robust",
        t_full,
        rms(&amp_err),
        "relative",
        None,
        "washboard 20",
    ));

    // Drift.
    for (method, sm) in [
        ("xcorr + Newton", SubsampleMethod::Newton),
        ("xcorr + parabola", SubsampleMethod::Parabolic),
    ] {
        let p = AnalysisParams {
            drift_subsample: sm,
            ..AnalysisParams::default()
        };
        let mut an = RotationAnalyzer::new();
        let t = time_us(reps, |i| {
            black_box(an.drift_xcorr(
                &Profile::new(&profiles[i % 16], PI),
                &Profile::new(&profiles[(i + 1) % 16], PI),
                0.15,
                &p,
            ));
        });
        let (e, crb) = drift_errors(n, 20.0, sm, trials, cfg.seed);
        rows.push(row(
            "drift",
            method,
            "fast",
            t,
            e,
            "m",
            Some(e / crb),
            "sinusoid k=20, 20 dB/bin, 2 FFTs incl.",
        ));
    }
    {
        let crests: Vec<Vec<f64>> = sess
            .iter()
            .map(|r| r.truth.crest_positions_m.clone())
            .collect();
        let t = time_us(reps, |i| {
            black_box(drift_tracking(
                &crests[i % 63],
                &crests[i % 63 + 1],
                PI,
                0.06,
            ));
        });
        let res = analyze_session(&input, &p_full);
        let e: Vec<f64> = res
            .rotations
            .iter()
            .skip(1)
            .filter_map(|r| r.drift_tracking_m_per_rotation)
            .map(|d| d - 0.0015)
            .collect();
        rows.push(row(
            "drift",
            "crest tracking (given crests)",
            "robust",
            t,
            rms(&e),
            "m",
            None,
            "washboard 20, drift 1.5 mm",
        ));
    }

    // The pattern test on measured-looking beds: red texture (1/k^2,
    // 1 mm rms) on a 4.46 m track, flat. The error is the fraction of
    // beds called a pattern: the old white-floor test beside the
    // continuum test, each timed on the same profiles.
    let bed = MeasuredBed {
        n_samples: n,
        ..MeasuredBed::default()
    };
    let beds: Vec<Vec<f64>> = (0..trials.min(64))
        .map(|i| generate_measured_bed(&bed, cfg.seed + 100 + i as u64).0)
        .collect();
    for (method, background) in [
        (
            "pattern vs continuum (default)",
            PatternBackground::Continuum,
        ),
        ("pattern vs white floor", PatternBackground::WhiteFloor),
    ] {
        let p = AnalysisParams {
            pattern_background: background,
            crest_methods: false,
            ..AnalysisParams::default()
        };
        let mut an = RotationAnalyzer::new();
        let t = time_us(reps, |i| {
            black_box(an.analyze(
                &Profile::new(&beds[i % beds.len()], bed.circumference_m),
                &p,
            ));
        });
        let false_patterns = beds
            .iter()
            .filter(|h| {
                an.analyze(&Profile::new(h, bed.circumference_m), &p)
                    .pattern
            })
            .count();
        rows.push(row(
            "pattern",
            method,
            "fast",
            t,
            false_patterns as f64 / beds.len() as f64,
            "false-pattern fraction",
            None,
            "flat bed, 1/k^2 texture 1 mm rms",
        ));
    }
    rows
}

/// Print benchmark rows as a table.
pub fn format_bench(rows: &[BenchRow]) -> String {
    let mut s = format!(
        "{:<12} {:<32} {:<8} {:>10} {:>8} {:>12} {:<10} {:>8}  {}\n",
        "metric", "method", "class", "us/rot", "x FFT", "rms error", "unit", "x sqrtCRB", "case"
    );
    for r in rows {
        let crb = r.crb_ratio.map_or("-".to_string(), |c| format!("{c:.3}"));
        let err = if r.rms_error.is_nan() {
            "-".to_string()
        } else {
            format!("{:.4e}", r.rms_error)
        };
        s += &format!(
            "{:<12} {:<32} {:<8} {:>10.2} {:>8.2} {:>12} {:<10} {:>8}  {}\n",
            r.metric,
            r.method,
            r.class,
            r.time_per_rotation_us,
            r.time_ratio,
            err,
            r.error_unit,
            crb,
            r.case
        );
    }
    s
}

/// One cell of the failure map.
#[derive(Debug, Clone, PartialEq)]
pub struct FailureRow {
    /// Method.
    pub method: &'static str,
    /// Swept parameter.
    pub axis: &'static str,
    /// Its value.
    pub value: f64,
    /// Error in the method's unit (see `tolerance`).
    pub error: f64,
    /// Tolerance in the same unit.
    pub tolerance: f64,
    /// `error <= tolerance`.
    pub pass: bool,
}

fn frow(
    method: &'static str,
    axis: &'static str,
    value: f64,
    error: f64,
    tolerance: f64,
) -> FailureRow {
    FailureRow {
        method,
        axis,
        value,
        error,
        tolerance,
        pass: error <= tolerance,
    }
}

/// Wrong-count fraction and RMS relative amplitude error of crest detection
/// and FFT on `trials` washboards from `cfg`.
fn washboard_scores(cfg: &RippleConfig, trials: usize, seed: u64) -> (f64, f64, f64, f64) {
    let mut an = RotationAnalyzer::new();
    let p = AnalysisParams::default();
    let (mut wrong, mut fft_wrong) = (0usize, 0usize);
    let (mut amp, mut famp) = (Vec::new(), Vec::new());
    for i in 0..trials {
        let (h, t) = generate_rotation(cfg, seed.wrapping_add(i as u64 * 7919));
        let m = an.analyze(&Profile::new(&h, cfg.circumference_m), &p);
        if m.ripple_count != Some(t.count) {
            wrong += 1;
        }
        if m.fft_wavenumber
            .is_none_or(|k| (k - f64::from(t.count)).abs() >= 0.5)
        {
            fft_wrong += 1;
        }
        amp.push(m.amplitude_m.map_or(1.0, |a| a / t.amplitude_m - 1.0));
        famp.push(
            m.fourier_amplitude_m
                .map_or(1.0, |a| a / t.fourier_amplitude_m - 1.0),
        );
    }
    let tr = trials.max(1) as f64;
    (
        wrong as f64 / tr,
        fft_wrong as f64 / tr,
        rms(&amp),
        rms(&famp),
    )
}

/// Error against tolerance for each method as noise, jitter, patch size and
/// harmonic content grow. Tolerances: wavenumber (over the detected
/// realisations) and drift 1.5 sqrt(CRB) (reported as the ratio, tolerance
/// 1.5); missed detections, counts: at most 5% of realisations; amplitude
/// 10% RMS relative; patch edges one wavelength.
pub fn failure_map(cfg: &BenchConfig) -> Vec<FailureRow> {
    let n = cfg.n_samples.max(64);
    let trials = (cfg.trials / 4).max(10);
    let mut rows = Vec::new();
    // Noise, on sinusoids (CRB ratio) and washboards (counts).
    for &snr in &[0.0, 5.0, 10.0, 15.0, 20.0, 30.0, 40.0] {
        for (m, est) in [
            ("wavenumber FFT+ML", PeakEstimator::MaximumLikelihood),
            ("wavenumber FFT+Quinn2", PeakEstimator::Quinn2),
            ("wavenumber FFT+Candan", PeakEstimator::Candan),
        ] {
            let (e, crb, missed) = wavenumber_errors(n, 20.3, snr, est, trials, cfg.seed);
            rows.push(frow(m, "snr_per_bin_db", snr, e / crb, 1.5));
            if est == PeakEstimator::MaximumLikelihood {
                rows.push(frow(
                    "pattern missed (sinusoid)",
                    "snr_per_bin_db",
                    snr,
                    missed,
                    0.05,
                ));
            }
        }
        for (m, sm) in [
            ("drift xcorr+Newton", SubsampleMethod::Newton),
            ("drift xcorr+parabola", SubsampleMethod::Parabolic),
        ] {
            let (e, crb) = drift_errors(n, snr, sm, trials, cfg.seed);
            rows.push(frow(m, "snr_per_bin_db", snr, e / crb, 1.5));
        }
        let mut wb = washboard(n);
        // per-bin SNR of the washboard's fundamental
        let fa = generate_rotation(
            &RippleConfig {
                noise_sigma_m: 0.0,
                ..wb.clone()
            },
            1,
        )
        .1
        .fourier_amplitude_m;
        wb.noise_sigma_m = noise_sigma_for_snr_per_bin(fa, n, snr);
        let (w, fw, a, fa_err) = washboard_scores(&wb, trials, cfg.seed);
        rows.push(frow("count crests", "snr_per_bin_db", snr, w, 0.05));
        rows.push(frow("count FFT", "snr_per_bin_db", snr, fw, 0.05));
        rows.push(frow("amplitude crest", "snr_per_bin_db", snr, a, 0.1));
        rows.push(frow(
            "amplitude Fourier",
            "snr_per_bin_db",
            snr,
            fa_err,
            0.1,
        ));
    }
    // Spacing jitter.
    for &j in &[0.0, 0.05, 0.1, 0.15, 0.2, 0.3] {
        let wb = RippleConfig {
            spacing_jitter: j,
            ..washboard(n)
        };
        let (w, fw, a, fa_err) = washboard_scores(&wb, trials, cfg.seed);
        rows.push(frow("count crests", "spacing_jitter", j, w, 0.05));
        rows.push(frow("count FFT", "spacing_jitter", j, fw, 0.05));
        rows.push(frow("amplitude crest", "spacing_jitter", j, a, 0.1));
        rows.push(frow("amplitude Fourier", "spacing_jitter", j, fa_err, 0.1));
    }
    // Patch size: fraction of the track covered by 30-per-circumference ripples.
    for &f in &[0.1, 0.2, 0.35, 0.5, 0.7, 0.85] {
        let lambda = PI / 30.0;
        let wb = RippleConfig {
            wavenumber: 30.0,
            patch: Some((0.5, f * PI)),
            ..washboard(n)
        };
        let (w, fw, _, _) = washboard_scores(&wb, trials, cfg.seed);
        rows.push(frow("count crests", "patch_fraction", f, w, 0.05));
        rows.push(frow("count FFT", "patch_fraction", f, fw, 0.05));
        let mut an = RotationAnalyzer::new();
        let mut edge = Vec::new();
        let mut cedge = Vec::new();
        for i in 0..trials {
            let (h, _) = generate_rotation(&wb, cfg.seed + i as u64);
            let m = an.analyze(&Profile::new(&h, PI), &AnalysisParams::default());
            let err = |p: Option<crate::Patch>| {
                p.map_or(PI, |p| {
                    let ds = (p.start_m - 0.5 + PI / 2.0).rem_euclid(PI) - PI / 2.0;
                    ds.abs().max((p.length_m - f * PI).abs())
                })
            };
            edge.push(err(m.patch) / lambda);
            cedge.push(err(m.crest_patch) / lambda);
        }
        rows.push(frow(
            "patch envelope (edges/lambda)",
            "patch_fraction",
            f,
            rms(&edge),
            1.0,
        ));
        rows.push(frow(
            "patch crest gaps (edges/lambda)",
            "patch_fraction",
            f,
            rms(&cedge),
            1.0,
        ));
    }
    // Harmonics: sinusoid plus a second harmonic of relative amplitude r.
    for &r in &[0.0, 0.1, 0.2, 0.3, 0.5] {
        let base = sinusoid(n, 20.0, 30.0, 0.05);
        let cfg_h = RippleConfig {
            shape: Shape::Sinusoid {
                harmonics: [r, 0.0, 0.0, 0.0],
            },
            ..base.clone()
        };
        let mut an = RotationAnalyzer::new();
        let mut wrong = 0usize;
        let mut kerr = Vec::new();
        for i in 0..trials {
            let (h, _) = generate_rotation(&cfg_h, cfg.seed + i as u64);
            let m = an.analyze(&Profile::new(&h, PI), &AnalysisParams::default());
            if m.ripple_count != Some(20) {
                wrong += 1;
            }
            kerr.push(m.fft_wavenumber.map_or(20.0, |k| k - 20.0));
        }
        let crb = crb_wavenumber_var(base.amplitude_m, base.noise_sigma_m, n).sqrt();
        rows.push(frow(
            "count crests",
            "harmonic2_ratio",
            r,
            wrong as f64 / trials as f64,
            0.05,
        ));
        rows.push(frow(
            "wavenumber FFT+ML",
            "harmonic2_ratio",
            r,
            rms(&kerr) / crb,
            1.5,
        ));
    }
    rows.extend(measured_bed_rows(n, trials, cfg.seed));
    rows
}

/// Fractions of `trials` beds called a pattern and counted exactly, by the
/// given settings.
fn measured_bed_scores(
    bed: &MeasuredBed,
    params: &AnalysisParams,
    trials: usize,
    seed: u64,
) -> (f64, f64) {
    let mut an = RotationAnalyzer::new();
    let (mut patterns, mut exact) = (0usize, 0usize);
    for i in 0..trials {
        let (h, count) = generate_measured_bed(bed, seed.wrapping_add(i as u64 * 7919));
        let m = an.analyze(&Profile::new(&h, bed.circumference_m), params);
        patterns += usize::from(m.pattern);
        exact += usize::from(m.pattern && m.ripple_count == Some(count));
    }
    let t = trials.max(1) as f64;
    (patterns as f64 / t, exact as f64 / t)
}

/// The axes of measured beds ([`MeasuredBed`]: 4.46 m track, red texture,
/// run-out, profiler noise), old method beside new: the background's
/// spectral slope (flat beds of 1 mm rms: false patterns; 20 ripples of
/// crest height 3x the rms: wrong counts), its rms over the crest height
/// (slope -2), and the shoulder height over the crest height (1/k^2
/// texture at a tenth of the crest height).
fn measured_bed_rows(n: usize, trials: usize, seed: u64) -> Vec<FailureRow> {
    let mut rows = Vec::new();
    let new = AnalysisParams::default();
    let white = AnalysisParams {
        pattern_background: PatternBackground::WhiteFloor,
        ..AnalysisParams::default()
    };
    let no_prominence = AnalysisParams {
        crest_min_prominence_fraction: 0.0,
        ..AnalysisParams::default()
    };
    let base = MeasuredBed {
        n_samples: n,
        ..MeasuredBed::default()
    };
    for slope in [0.0, -0.5, -1.0, -1.5, -2.0, -2.5, -3.0] {
        let flat = MeasuredBed {
            background_slope: slope,
            ..base.clone()
        };
        let (fa_new, _) = measured_bed_scores(&flat, &new, trials, seed);
        let (fa_old, _) = measured_bed_scores(&flat, &white, trials, seed);
        rows.push(frow(
            "pattern false alarm (continuum)",
            "background_slope",
            slope,
            fa_new,
            0.05,
        ));
        rows.push(frow(
            "pattern false alarm (white floor)",
            "background_slope",
            slope,
            fa_old,
            0.05,
        ));
        let rippled = MeasuredBed {
            ripples: Some((20.0, 3.0 * base.background_rms_m)),
            ..flat
        };
        let (_, ex_new) = measured_bed_scores(&rippled, &new, trials, seed);
        let (_, ex_old) = measured_bed_scores(&rippled, &white, trials, seed);
        rows.push(frow(
            "count crests (continuum)",
            "background_slope",
            slope,
            1.0 - ex_new,
            0.05,
        ));
        rows.push(frow(
            "count crests (white floor)",
            "background_slope",
            slope,
            1.0 - ex_old,
            0.05,
        ));
    }
    for ratio in [0.05, 0.1, 0.2, 0.33, 0.5, 0.75, 1.0] {
        let bed = MeasuredBed {
            ripples: Some((20.0, base.background_rms_m / ratio)),
            ..base.clone()
        };
        let (found, exact) = measured_bed_scores(&bed, &new, trials, seed);
        rows.push(frow(
            "pattern missed (continuum)",
            "background_over_height",
            ratio,
            1.0 - found,
            0.05,
        ));
        rows.push(frow(
            "count crests (continuum)",
            "background_over_height",
            ratio,
            1.0 - exact,
            0.05,
        ));
    }
    for shoulder in [0.0, 0.1, 0.2, 0.3, 0.4, 0.5] {
        let bed = MeasuredBed {
            ripples: Some((20.0, 10.0 * base.background_rms_m)),
            shoulder_fraction: shoulder,
            ..base.clone()
        };
        let (_, ex_new) = measured_bed_scores(&bed, &new, trials, seed);
        let (_, ex_old) = measured_bed_scores(&bed, &no_prominence, trials, seed);
        rows.push(frow(
            "count crests (prominence)",
            "shoulder_over_height",
            shoulder,
            1.0 - ex_new,
            0.05,
        ));
        rows.push(frow(
            "count crests (height only)",
            "shoulder_over_height",
            shoulder,
            1.0 - ex_old,
            0.05,
        ));
    }
    rows
}

/// Print the failure map as a table.
pub fn format_failure_map(rows: &[FailureRow]) -> String {
    let mut s = format!(
        "{:<32} {:<16} {:>8} {:>12} {:>10}  {}\n",
        "method", "axis", "value", "error", "tolerance", "pass"
    );
    for r in rows {
        s += &format!(
            "{:<32} {:<16} {:>8.3} {:>12.4} {:>10.3}  {}\n",
            r.method,
            r.axis,
            r.value,
            r.error,
            r.tolerance,
            if r.pass { "ok" } else { "FAIL" }
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_runs_small() {
        let rows = run(&BenchConfig {
            n_samples: 256,
            timing_rotations: 2,
            trials: 4,
            seed: 3,
        });
        assert!(rows.len() >= 10);
        assert!(
            rows.iter()
                .all(|r| r.time_per_rotation_us.is_finite() && r.time_per_rotation_us >= 0.0)
        );
        assert!(format_bench(&rows).lines().count() == rows.len() + 1);
    }
}
