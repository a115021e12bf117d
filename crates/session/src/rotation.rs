//! The unit of data: one rotation of the table (or one DEM pass).

/// The bed height along the track, sampled at positions `x_m` in
/// `[0, circumference)`, increasing.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BedProfile {
    pub x_m: Vec<f64>,
    pub height_m: Vec<f64>,
}

/// The wheel along one rotation: time since the rotation began, position
/// on the track, height of the wheel's lowest point, and whether it
/// touches the bed there; and, where the source measures it (the DEM), the
/// force of the bed on the wheel (its weight excluded).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WheelTrack {
    pub t_s: Vec<f64>,
    pub x_m: Vec<f64>,
    pub z_m: Vec<f64>,
    pub in_contact: Vec<bool>,
    /// Horizontal force of the bed on the wheel (N), one per sample, or
    /// empty when not measured.
    pub fx_n: Vec<f64>,
    /// Vertical force of the bed on the wheel (N), as `fx_n`.
    pub fz_n: Vec<f64>,
    /// Whether each sample is a measurement: `false` where the sensor sat
    /// at a rail (an ADC count of 0 or full scale) or outside its
    /// calibrated range. The sample is kept as the sensor gave it, so that
    /// nothing recorded is lost, but no measure or figure uses it. Empty
    /// when every sample is valid (all simulated sources).
    pub valid: Vec<bool>,
}

impl WheelTrack {
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Whether sample `i` is a measurement (see [`WheelTrack::valid`]).
    pub fn is_valid(&self, i: usize) -> bool {
        self.valid.get(i).copied().unwrap_or(true)
    }

    /// Samples marked invalid.
    pub fn invalid_count(&self) -> usize {
        self.valid.iter().filter(|v| !**v).count()
    }
}

/// One rotation as the session stores it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Rotation {
    /// Rotation number; successive rotations need not be consecutive
    /// (an import may name rotations 5 and 80).
    pub rotation: u32,
    /// Start of the rotation, seconds after the session was created, when
    /// the source has a clock (imported profiles have none).
    pub start_t_s: Option<f64>,
    /// Time between the trigger pulses that bound it, when known.
    pub period_s: Option<f64>,
    /// Bed speed under the wheel, when known.
    pub speed_m_s: Option<f64>,
    /// Samples the source lost during this rotation.
    pub dropped_samples: u32,
    pub profile: BedProfile,
    pub wheel: WheelTrack,
}

impl Rotation {
    /// Checks that the columns line up and hold finite numbers, so that a
    /// bad rotation is refused before it reaches the journal.
    pub fn check(&self) -> Result<(), String> {
        let r = self.rotation;
        if self.profile.x_m.len() != self.profile.height_m.len() {
            return Err(format!(
                "rotation {r}: profile has {} positions but {} heights",
                self.profile.x_m.len(),
                self.profile.height_m.len()
            ));
        }
        let w = &self.wheel;
        let n = w.t_s.len();
        if w.x_m.len() != n || w.z_m.len() != n || w.in_contact.len() != n {
            return Err(format!(
                "rotation {r}: wheel columns differ in length (t {n}, x {}, z {}, contact {})",
                w.x_m.len(),
                w.z_m.len(),
                w.in_contact.len()
            ));
        }
        if w.fx_n.len() != w.fz_n.len() || !(w.fx_n.is_empty() || w.fx_n.len() == n) {
            return Err(format!(
                "rotation {r}: wheel forces have {} and {} entries for {n} samples (give both or neither)",
                w.fx_n.len(),
                w.fz_n.len()
            ));
        }
        if !(w.valid.is_empty() || w.valid.len() == n) {
            return Err(format!(
                "rotation {r}: wheel validity has {} entries for {n} samples (give one per sample or none)",
                w.valid.len()
            ));
        }
        let columns: [(&str, &[f64]); 7] = [
            ("profile x_m", &self.profile.x_m),
            ("profile height_m", &self.profile.height_m),
            ("wheel t_s", &w.t_s),
            ("wheel x_m", &w.x_m),
            ("wheel z_m", &w.z_m),
            ("wheel fx_n", &w.fx_n),
            ("wheel fz_n", &w.fz_n),
        ];
        for (name, values) in columns {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(format!("rotation {r}: {name}[{i}] is {}", values[i]));
            }
        }
        for (name, v) in [
            ("start_t_s", self.start_t_s),
            ("period_s", self.period_s),
            ("speed_m_s", self.speed_m_s),
        ] {
            if let Some(v) = v
                && !v.is_finite()
            {
                return Err(format!("rotation {r}: {name} is {v}"));
            }
        }
        Ok(())
    }
}
