//! Ripple metrics and events on periodic bed profiles.
//!
//! Input is one rotation's bed profile: heights (metres) sampled evenly on
//! the periodic track, sample `i` at `x = i C / N` ([`Profile`]). Everything
//! is SI; nothing here panics on any input (empty, constant, NaN, huge):
//! undefined metrics are `None`, and [`RotationMetrics::input_ok`] says
//! whether the profile was usable (at least 16 finite samples, a finite
//! positive circumference).
//!
//! Entry points: [`analyze_session`] for a session (what the CLI calls),
//! [`analyze_rotation`] / [`RotationAnalyzer::analyze`] for one rotation
//! (the analyzer keeps FFT plans and scratch buffers), [`drift_xcorr`] and
//! [`drift_tracking`] for drift, [`fit_critical_speed`], [`froude_number`]
//! and [`scaled_wavelength`] across sessions, [`airborne_fraction`] for
//! wheel tracks. The measures that need no pattern to be detected (bed
//! roughness, box modes, flights, fits, hierarchy errors) are in
//! [`measures`], with [`lagged_drift`] beside the other drifts.
//!
//! | metric | fast method | robust method |
//! | --- | --- | --- |
//! | pattern present | most significant ripple-band bin against the bed's own continuum (a robust log-log polynomial fit to the periodogram, [`background`]), false-alarm probability `pattern_false_alarm` per rotation on white and red (1/k^0..1/k^3) backgrounds alike | — |
//! | count / wavenumber | real FFT + interpolated peak ([`PeakEstimator`]: maximum likelihood by default, Quinn 2, Candan) → `fft_wavenumber` | circular crest detection with hysteresis, relative-height and prominence pruning ([`crests`]) → `ripple_count` |
//! | amplitude | amplitude of the dominant Fourier component (`fourier_amplitude_m`, a sinusoid's semi-amplitude) | mean crest height above the two adjacent troughs (`amplitude_m`, peak-to-trough) |
//! | wavelength | `C / fft_wavenumber` | `C / ripple_count`, local crest spacing |
//! | patch | windowed energy of the band-passed profile ([`patch`]) | gaps between crests |
//! | drift | band-limited circular cross-correlation, Newton sub-sample refinement ([`drift_xcorr`]) | tracking of crests or of steep (lee) faces, whichever pairs up more consistently, median displacement ([`drift_tracking`]) |
//! | drift over several passes, no pattern needed | — | the lag maximising the cross-correlation of the 40 mm-smoothed beds `lag` passes apart, the wheel's fixed crater masked, median over pairs ([`lagged_drift`]) |
//! | roughness | rms about the mean ([`bed_rms_m`]) | rms of the 40 mm periodic running mean, grain texture mostly removed ([`smoothed_rms_m`]); growth start against the early passes ([`roughness_growth`]) |
//! | long wavelength in a periodic box | strongest long mode of the mean mode amplitudes, and the modes within 70 % of it ([`ModeSpectrum::long_modes`]) | power-weighted centroid wavenumber, not held to the box's `n / C` |
//! | wheel flights | take-offs from the contact flag, joined across pass boundaries ([`wheel_flights`]) | length-weighted mean flight `sum l^2 / sum l` ([`flight_summary`]) |
//!
//! Across rotations ([`analyze_session`]): drift (m per rotation, m/s),
//! growth rate, onset by a CUSUM whose false-alarm rate is computed from
//! the exact null law of its input ([`events`]), coarsening table (merges
//! and splits with positions). Across sessions ([`sweep`]): critical speed
//! with a least-squares uncertainty (the hinge of [`measures::fits`]), the
//! rms slope's rising zero crossing and the flat/growing bracket, Froude
//! number, scaled wavelength; laws across a scan: [`fit_proportional`],
//! [`fit_power_law`], [`fit_line`].
//! Cramer-Rao bounds for wavenumber and shift: [`bounds`]. Synthetic
//! profiles with known truth: [`synthetic`]. Benchmark and failure map:
//! [`bench`](mod@bench) (`cargo run --release -p washboard-analysis --example bench`).
//!
//! **Tolerances** (each asserted by a test in `tests/`, derived from the
//! bounds where one applies):
//! - wavenumber, sinusoid at 20 dB per-bin SNR: RMS error of the ML
//!   estimator <= 1.5 sqrt(CRB) (measured ~1.0x), Quinn <= 1.5x (~1.1x),
//!   Candan <= 2x (~1.5x at fractional wavenumbers);
//! - drift by cross-correlation, two noisy rotations at 20 dB per bin:
//!   RMS error <= 1.5 sqrt(CRB) (measured ~1.05x);
//! - crest count exact for washboard ripples (32 degree lee face, 40% flat,
//!   jitter, height spread) from about 25 dB per bin; crest height within
//!   5-10%; patch edges within one wavelength; merges and splits at the
//!   right rotation +-1 and within half a wavelength;
//! - onset alarm no later than the rotation where the pattern reaches
//!   13 dB per bin, no alarm before it starts; false alarms on pure noise
//!   at the stated rate (+-40%, measured +8%);
//! - critical speed: two-sigma intervals cover the truth in 85-99% of
//!   synthetic sweeps;
//! - measured-looking beds ([`synthetic::MeasuredBed`], `tests/red_beds.rs`:
//!   4096 samples on a 4.46 m track, red texture of slope 0 to -3 and rms
//!   0.5-3 mm, run-out, profiler noise): flat beds called a pattern in
//!   none of 480 (target <= 5 %); ripples of semi-amplitude 3x the texture
//!   rms (crest height 6x), with shoulders up to 20 % of the crest height,
//!   detected and counted exactly in >= 97 % of every cell. At crest height
//!   3x the rms, twenty ripples are always detected but counted exactly in
//!   89 % on 1/k beds, and nine uneven ripples detected in 69-100 %.
//!
//! The failure map ([`bench::failure_map`]) shows where each method stops
//! meeting these: below ~12 dB per bin (threshold effect) for wavenumber
//! and drift, below ~25 dB per bin (N = 4096) or above ~12% spacing jitter
//! for crest counts, and by design for the FFT "count" of a patch. Its
//! measured-bed axes (background slope, background rms over crest height,
//! shoulder over crest height) put the old white-floor test and the
//! height-only crest count beside the methods that replace them.
//!
//! Amplitude conventions: `amplitude_m` is a crest's height above the mean
//! of its two troughs (for a sinusoid `2A`); `fourier_amplitude_m` is the
//! amplitude of the dominant Fourier component (for a sinusoid `A`). They
//! differ for asymmetric ripples, which is the point of reporting both.
//!
//! Performance (release, one core, N = 4096, see the benchmark): the fast
//! methods of a session take about 80-105 microseconds per rotation, all
//! methods about 150-175 (the spread is load from other processes).

// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which is how
// invalid input is rejected without panicking.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod background;
pub mod bench;
pub mod bounds;
pub mod crests;
pub mod drift;
pub mod events;
pub mod measures;
pub mod patch;
pub mod saturation;
pub mod spectrum;
pub mod sweep;
pub mod synthetic;

mod analyzer;
mod session;

pub use analyzer::RotationAnalyzer;
pub use drift::{
    CrestMatching, LaggedDrift, LaggedDriftParams, SubsampleMethod, drift_tracking, lagged_drift,
};
pub use events::{CoarseningEvent, CoarseningKind};
pub use measures::{
    Flight, FlightSummary, GrowthParams, HingeFit, LevelErrors, LineFit, LongModes, Mode,
    ModeParams, ModeSpectrum, PassMetrics, PatternMeans, PowerLawFit, ProportionalFit,
    RoughnessGrowth, Smoothing, TailInput, TailMeasures, bed_rms_m, fit_hinge, fit_line,
    fit_power_law, fit_proportional, flight_summary, late_pattern_means, level_errors,
    roughness_growth, smoothed_profile_m, smoothed_rms_m, spectral_wavelength_m, tail_measures,
    wheel_flights, window_median,
};
pub use patch::Patch;
pub use saturation::{Saturation, saturation};
pub use session::{Growth, Onset, RotationRecord, SessionAnalysis, analyze_session};
pub use spectrum::PeakEstimator;
pub use sweep::{
    CriticalSpeed, NoBracket, NoCrossing, RisingCrossing, fit_critical_speed, froude_number,
    onset_bracket, rising_zero_crossing, scaled_wavelength,
};

/// One rotation's bed profile on the periodic track.
#[derive(Debug, Clone, Copy)]
pub struct Profile<'a> {
    /// Bed heights, metres; sample `i` at `x = i * circumference_m / len`.
    pub heights_m: &'a [f64],
    /// Track length of one rotation, metres.
    pub circumference_m: f64,
}

impl<'a> Profile<'a> {
    /// A profile from heights and circumference.
    pub fn new(heights_m: &'a [f64], circumference_m: f64) -> Self {
        Self {
            heights_m,
            circumference_m,
        }
    }

    /// Sample spacing, metres (NaN-free only for a valid profile).
    pub fn dx_m(&self) -> f64 {
        self.circumference_m / self.heights_m.len().max(1) as f64
    }
}

/// Analysis settings. Every default is stated on its field; `Default`
/// gives exactly those.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisParams {
    /// Number of once-per-rotation harmonics removed as table run-out
    /// (bins `1..=tilt_harmonics`, plus the mean). Default `2`.
    pub tilt_harmonics: usize,
    /// Shortest ripple wavelength searched, metres. Default `0.02` (the
    /// paper's ripples are 50-500 mm).
    pub min_wavelength_m: f64,
    /// Longest ripple wavelength searched, metres. Default `0.6` (the
    /// paper's longest is 500 mm). Besides the tilt harmonics, this keeps
    /// out the low-wavenumber "mound" of a short patch of positive bumps,
    /// which would otherwise outshine the ripple line; `f64::INFINITY`
    /// searches down to the first bin above the tilt.
    pub max_wavelength_m: f64,
    /// Fewest samples per wavelength searched. Default `4.0`.
    pub min_samples_per_wavelength: f64,
    /// What a ripple line is tested against. Default
    /// [`PatternBackground::Continuum`].
    pub pattern_background: PatternBackground,
    /// Probability that a featureless profile is declared a pattern, per
    /// rotation. Default `1e-4` (a 500-rotation noise session flags one
    /// rotation with probability ~5%).
    pub pattern_false_alarm: f64,
    /// A pattern also needs its strongest ripple-band line to reach this
    /// amplitude, metres. Default `0.0`: the line test against the bed's
    /// own continuum ([`background`]) decides alone, on every source. A
    /// user who knows a smallest ripple worth reporting may set it.
    pub min_pattern_amplitude_m: f64,
    /// Peak estimator for `fft_wavenumber`. Default
    /// [`PeakEstimator::MaximumLikelihood`].
    pub peak_estimator: PeakEstimator,
    /// Newton iterations of the ML estimator (quadratic convergence from the
    /// Candan start, so two reach the noise floor). Default `2`.
    pub ml_iterations: u32,
    /// Run the crest-based (robust) methods: count, crest heights, crest
    /// positions, crest patch, tracking drift. `false` leaves only the fast
    /// spectral methods (pattern, wavenumber, Fourier amplitude, envelope
    /// patch, cross-correlation drift). Default `true`.
    pub crest_methods: bool,
    /// Gaussian low-pass before crest detection: its 1-sigma cutoff in
    /// multiples of the dominant wavenumber. Default `4.0` (keeps the
    /// asymmetric shape, removes most noise).
    pub crest_lowpass_harmonics: f64,
    /// Gaussian smoothing (kernel standard deviation, metres) of the
    /// profile on which crest and trough heights are measured, once the
    /// crests are found on the smoother detection profile. Default `0.003`
    /// (keeps a 30 degree lee face of a few-mm ripple sharp).
    pub crest_height_smoothing_m: f64,
    /// Crest hysteresis, in noise sigmas of the low-passed profile.
    /// Default `4.0`.
    pub crest_hysteresis_sigmas: f64,
    /// Crests lower than this fraction of the highest are pruned.
    /// Default `0.25`.
    pub crest_min_relative_height: f64,
    /// A crest counts only when its prominence (height above the higher
    /// of its two troughs) is at least this fraction of the median crest
    /// height (peak to trough). Default `0.35`: a shoulder on a ripple's
    /// flank up to 20 % of the ripple's height, plus the background's
    /// wiggle on it, stays below; a ripple dying in a merge is dropped
    /// when it is about a third of its neighbours' height, close to where
    /// the relative-height rule above dropped it before.
    pub crest_min_prominence_fraction: f64,
    /// Envelope window for patch detection, in dominant wavelengths.
    /// Default `1.0`.
    pub patch_window_wavelengths: f64,
    /// Envelope threshold as a fraction of its 90th percentile. Default `0.25`
    /// (half the largest local amplitude).
    pub patch_threshold_fraction: f64,
    /// The envelope threshold is at least this many times the noise power
    /// of the low-passed profile. Default `4.0`.
    pub patch_noise_factor: f64,
    /// A run covering at least this fraction of the track is "the whole
    /// track" (no patch). Default `0.9`.
    pub patch_full_coverage: f64,
    /// Cross-correlation keeps only bins whose power exceeds this many
    /// times the noise power per bin in both rotations. Default `4.0`.
    pub drift_bin_snr_gate: f64,
    /// Sub-sample refinement of the cross-correlation. Default
    /// [`SubsampleMethod::Newton`].
    pub drift_subsample: SubsampleMethod,
    /// Crest-tracking gate, in wavelengths. Default `0.4`.
    pub tracking_gate_wavelengths: f64,
    /// CUSUM false alarms per noise-only rotation (the inverse of the
    /// in-control average run length). Default `1e-4`: a false onset in a
    /// 500-rotation noise session has probability ~5%.
    pub onset_false_alarm_per_rotation: f64,
    /// CUSUM reference subtracted from each Exp(1)-under-noise score.
    /// Default `2.0`.
    pub onset_cusum_reference: f64,
    /// A new crest count is an event only when held this many patterned
    /// rotations. Default `2`.
    pub coarsening_persistence: u32,
    /// A session of two rotations or more is a washboard only when its
    /// strongest band line grew by this factor from the first to the last
    /// ([`SessionAnalysis::washboard`]). Default `2.0`: a bed's texture
    /// changes by tens of percent between rotations, while a washboard
    /// grows from a flat bed by an order of magnitude (2 mm to 12-40 mm on
    /// measured beds); a recording that starts on an already rippled bed
    /// needs this set to 0.
    pub growth_min_ratio: f64,
}

impl Default for AnalysisParams {
    fn default() -> Self {
        Self {
            tilt_harmonics: 2,
            min_wavelength_m: 0.02,
            max_wavelength_m: 0.6,
            min_samples_per_wavelength: 4.0,
            pattern_background: PatternBackground::Continuum,
            pattern_false_alarm: 1e-4,
            min_pattern_amplitude_m: 0.0,
            peak_estimator: PeakEstimator::MaximumLikelihood,
            ml_iterations: 2,
            crest_methods: true,
            crest_lowpass_harmonics: 4.0,
            crest_height_smoothing_m: 0.003,
            crest_hysteresis_sigmas: 4.0,
            crest_min_relative_height: 0.25,
            crest_min_prominence_fraction: 0.45,
            patch_window_wavelengths: 1.0,
            patch_threshold_fraction: 0.25,
            patch_noise_factor: 4.0,
            patch_full_coverage: 0.9,
            drift_bin_snr_gate: 4.0,
            drift_subsample: SubsampleMethod::Newton,
            tracking_gate_wavelengths: 0.4,
            onset_false_alarm_per_rotation: 1e-4,
            onset_cusum_reference: 2.0,
            coarsening_persistence: 2,
            growth_min_ratio: 2.0,
        }
    }
}

/// The null hypothesis of the pattern test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PatternBackground {
    /// The bed's own continuum, fitted to its periodogram
    /// ([`background`]): right for measured beds, whose texture is red.
    #[default]
    Continuum,
    /// White noise at the floor estimated from the wavenumbers above the
    /// ripple band: right only when the bed is flat to within the
    /// profiler's white noise. Kept to chart where it fails.
    WhiteFloor,
}

/// Metrics of one rotation. Metres and cycles per circumference.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RotationMetrics {
    /// The profile was usable (>= 16 samples, finite, positive circumference).
    pub input_ok: bool,
    /// A ripple pattern stands above the noise floor (false-alarm
    /// probability `pattern_false_alarm` per rotation).
    pub pattern: bool,
    /// Detection score `-ln P0(max band bin >= observed)`, Exp(1) under a
    /// featureless background whatever its spectral slope; 0 if unusable
    /// or when the strongest band line is below `min_pattern_amplitude_m`.
    pub detection_score: f64,
    /// The most significant band bin's power over the bed's continuum
    /// there (over the white floor when no continuum could be fitted).
    pub peak_power_ratio: f64,
    /// Amplitude of the most significant band line (semi-amplitude,
    /// metres), pattern or not: what the session's growth compares.
    pub line_amplitude_m: f64,
    /// Local log-log slope of the fitted continuum at that bin (`0` white,
    /// `-2` a random-walk-like bed); `None` without a continuum fit.
    pub background_ln_slope: Option<f64>,
    /// Ripple-band DFT bins searched, inclusive, when any.
    pub band: Option<(u32, u32)>,
    /// Number of crests (robust method) when a pattern is present.
    pub ripple_count: Option<u32>,
    /// Dominant wavenumber, cycles per circumference, fractional (fast method).
    pub fft_wavenumber: Option<f64>,
    /// Wavelength: `C / ripple_count` when the pattern covers the track,
    /// the mean crest spacing when it is a patch.
    pub wavelength_m: Option<f64>,
    /// `C / fft_wavenumber`.
    pub fft_wavelength_m: Option<f64>,
    /// Mean spacing of consecutive crests, gaps longer than 1.5x the median
    /// gap excluded (flat stretches outside a patch, vanished ripples).
    pub mean_crest_spacing_m: Option<f64>,
    /// Mean crest height above the mean of its two adjacent troughs.
    pub amplitude_m: Option<f64>,
    /// Amplitude of the dominant Fourier component (semi-amplitude).
    pub fourier_amplitude_m: Option<f64>,
    /// Crest positions, metres, increasing, in `[0, C)`.
    pub crest_positions_m: Vec<f64>,
    /// Height of each crest above its adjacent troughs, metres.
    pub crest_heights_m: Vec<f64>,
    /// Position of the steepest point of each crest's steeper face (the lee
    /// face of an asymmetric ripple), metres, same order as the crests;
    /// empty when the face is not resolved (slope peak narrower than 4
    /// samples). Crest tracking follows these when present: a steep face is
    /// a much sharper feature than a rounded crest.
    pub steep_face_positions_m: Vec<f64>,
    /// Patch from the windowed band energy, when it does not cover the track.
    pub patch: Option<Patch>,
    /// Patch from the gaps between crests, when one gap stands out.
    pub crest_patch: Option<Patch>,
    /// Where the local ripple energy is largest, metres.
    pub energy_peak_position_m: Option<f64>,
    /// Robust per-sample white-noise standard deviation, metres (0 if unusable).
    pub noise_floor_m: f64,
}

/// Metrics of one rotation with a fresh analyzer (allocates FFT plans;
/// use [`RotationAnalyzer`] for many rotations).
pub fn analyze_rotation(p: &Profile<'_>, params: &AnalysisParams) -> RotationMetrics {
    RotationAnalyzer::new().analyze(p, params)
}

/// Drift between two rotations by band-limited cross-correlation, metres
/// per rotation, forward positive, searched within `+-expected_wavelength_m / 2`.
/// `None` when either profile is unusable, they differ in length or
/// circumference, or no ripple-band bin is significant in both.
pub fn drift_xcorr(
    prev: &Profile<'_>,
    next: &Profile<'_>,
    expected_wavelength_m: f64,
    params: &AnalysisParams,
) -> Option<f64> {
    RotationAnalyzer::new().drift_xcorr(prev, next, expected_wavelength_m, params)
}

/// Fraction of samples where the wheel is airborne: wheel bottom more than
/// `contact_tolerance_m` above the bed under it. Pairs with a non-finite
/// value are skipped; `None` when no valid pair remains.
pub fn airborne_fraction(
    wheel_z_m: &[f64],
    bed_under_wheel_m: &[f64],
    contact_tolerance_m: f64,
) -> Option<f64> {
    let tol = if contact_tolerance_m.is_finite() {
        contact_tolerance_m
    } else {
        0.0
    };
    let (mut air, mut total) = (0usize, 0usize);
    for (&w, &b) in wheel_z_m.iter().zip(bed_under_wheel_m) {
        if w.is_finite() && b.is_finite() {
            total += 1;
            if w - b > tol {
                air += 1;
            }
        }
    }
    (total > 0).then(|| air as f64 / total as f64)
}

/// Fraction of the measured samples flagged as not in contact; `valid`
/// marks which samples are measurements (empty: all), so that a sensor at
/// its rail is not counted as a flight. `None` when no sample is measured.
pub fn airborne_fraction_from_contact(in_contact: &[bool], valid: &[bool]) -> Option<f64> {
    let measured = |i: usize| valid.get(i).copied().unwrap_or(true);
    let total = (0..in_contact.len()).filter(|&i| measured(i)).count();
    let air = (0..in_contact.len())
        .filter(|&i| measured(i) && !in_contact[i])
        .count();
    (total > 0).then(|| air as f64 / total as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn airborne() {
        assert_eq!(
            airborne_fraction(&[0.0, 1.0, 2.0, f64::NAN], &[0.0, 0.0, 0.0, 0.0], 0.5),
            Some(2.0 / 3.0)
        );
        assert_eq!(airborne_fraction(&[], &[], 0.1), None);
        assert_eq!(
            airborne_fraction_from_contact(&[true, false, true, true], &[]),
            Some(0.25)
        );
        assert_eq!(airborne_fraction_from_contact(&[], &[]), None);
        // Two samples at a rail (not in contact, not measured) are not flights.
        assert_eq!(
            airborne_fraction_from_contact(
                &[true, false, false, false],
                &[true, true, false, false]
            ),
            Some(0.5)
        );
        assert_eq!(airborne_fraction_from_contact(&[false], &[false]), None);
    }
}
