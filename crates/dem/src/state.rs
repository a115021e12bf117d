//! The serialisable engine state and a small binary checkpoint format.
//!
//! [`State`] holds plain `Vec` fields, one entry per body in the engine's
//! internal order (which is kept by [`crate::Simulation::from_state`], so a
//! resumed run is bit-identical to an uninterrupted one). The checkpoint
//! file is little-endian: the magic `WBDEMCK4`, then the fields in the
//! order of the struct, each vector as a `u64` length followed by its
//! elements (`bool` as one byte, `Option<f64>` as an `f64` with NaN for
//! `None`). `WBDEMCK3` files (before square bodies) are the same without
//! the last field and still read.

use std::io::{Read, Write};
use std::path::Path;

use crate::error::DemError;

const MAGIC: &[u8; 8] = b"WBDEMCK4";
/// The format before square bodies: no `square_side_m`.
const MAGIC_V3: &[u8; 8] = b"WBDEMCK3";

/// Everything needed to continue a run exactly (with the same parameters).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct State {
    /// Simulated time.
    pub t_s: f64,
    /// Steps taken since the simulation started.
    pub step: u64,
    /// Time step the state was produced with (informative).
    pub dt_s: f64,
    /// Body id (index in the initial grain list).
    pub id: Vec<u32>,
    /// Position x (m), in `[0, L)`.
    pub x_m: Vec<f64>,
    /// Position y (m).
    pub y_m: Vec<f64>,
    /// Velocity x (m/s).
    pub vx_m_s: Vec<f64>,
    /// Velocity y (m/s).
    pub vy_m_s: Vec<f64>,
    /// Angular velocity (rad/s, counter-clockwise).
    pub omega_rad_s: Vec<f64>,
    /// Radius (m).
    pub radius_m: Vec<f64>,
    /// Mass (kg).
    pub mass_kg: Vec<f64>,
    /// Fixed body (does not move).
    pub fixed: Vec<bool>,
    /// Imposed horizontal velocity, if any.
    pub imposed_vx_m_s: Vec<Option<f64>>,
    /// Vertical position held (vertical velocity zero). Empty in
    /// checkpoints written before it existed, which means all false.
    pub vertical_held: Vec<bool>,
    /// Rotation locked (angular velocity kept).
    pub rotation_locked: Vec<bool>,
    /// Force x at the current step (N), gravity included.
    pub fx_n: Vec<f64>,
    /// Force y (N).
    pub fy_n: Vec<f64>,
    /// Torque (N m).
    pub torque_n_m: Vec<f64>,
    /// Tangential spring against the floor (m).
    pub floor_xi_m: Vec<f64>,
    /// Tangential spring against the ceiling (m).
    pub ceiling_xi_m: Vec<f64>,
    /// Engine-internal half-step velocities `v(t - dt/2)` (empty right
    /// after construction); kept so a resumed run is bit-identical.
    pub vx_half_m_s: Vec<f64>,
    /// See `vx_half_m_s`.
    pub vy_half_m_s: Vec<f64>,
    /// See `vx_half_m_s`.
    pub omega_half_rad_s: Vec<f64>,
    /// Contact history: id of the first body of the pair (the one earlier
    /// in the internal order).
    pub contact_i: Vec<u32>,
    /// Contact history: id of the second body.
    pub contact_j: Vec<u32>,
    /// Tangential spring elongation (m) along `t = (-n_y, n_x)`, `n` from
    /// the first body to the second.
    pub contact_xi_m: Vec<f64>,
    /// Frozen by the active zone (empty = none frozen).
    pub frozen: Vec<bool>,
    /// Side of each square body (m), 0 for a disk (empty = all disks).
    pub square_side_m: Vec<f64>,
}

impl State {
    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// True when there are no bodies.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Writes a checkpoint file (atomically: a temporary file is renamed).
    pub fn write_checkpoint(&self, path: &Path) -> Result<(), DemError> {
        let io = |error| DemError::Io {
            path: path.to_path_buf(),
            error,
        };
        let tmp = path.with_extension("tmp");
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp).map_err(io)?);
        let mut buf = Vec::with_capacity(64 + self.len() * 160);
        self.encode(&mut buf);
        w.write_all(&buf).map_err(io)?;
        let f = w.into_inner().map_err(|e| io(e.into_error()))?;
        f.sync_all().map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)?;
        Ok(())
    }

    /// Reads a checkpoint written by [`State::write_checkpoint`].
    pub fn read_checkpoint(path: &Path) -> Result<State, DemError> {
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|mut f| f.read_to_end(&mut bytes))
            .map_err(|error| DemError::Io {
                path: path.to_path_buf(),
                error,
            })?;
        State::decode(&bytes).map_err(|reason| DemError::Checkpoint {
            path: path.to_path_buf(),
            reason,
        })
    }

    /// Encodes into bytes (the checkpoint file content).
    pub fn encode(&self, b: &mut Vec<u8>) {
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&self.t_s.to_le_bytes());
        b.extend_from_slice(&self.step.to_le_bytes());
        b.extend_from_slice(&self.dt_s.to_le_bytes());
        put_u32s(b, &self.id);
        for v in [
            &self.x_m,
            &self.y_m,
            &self.vx_m_s,
            &self.vy_m_s,
            &self.omega_rad_s,
            &self.radius_m,
            &self.mass_kg,
        ] {
            put_f64s(b, v);
        }
        put_bools(b, &self.fixed);
        let imp: Vec<f64> = self
            .imposed_vx_m_s
            .iter()
            .map(|v| v.unwrap_or(f64::NAN))
            .collect();
        put_f64s(b, &imp);
        put_bools(b, &self.rotation_locked);
        for v in [
            &self.fx_n,
            &self.fy_n,
            &self.torque_n_m,
            &self.floor_xi_m,
            &self.ceiling_xi_m,
            &self.vx_half_m_s,
            &self.vy_half_m_s,
            &self.omega_half_rad_s,
        ] {
            put_f64s(b, v);
        }
        put_u32s(b, &self.contact_i);
        put_u32s(b, &self.contact_j);
        put_f64s(b, &self.contact_xi_m);
        put_bools(b, &self.frozen);
        put_f64s(b, &self.square_side_m);
        // Last and optional, so checkpoints written before it still decode.
        put_bools(b, &self.vertical_held);
    }

    /// Decodes bytes written by [`State::encode`].
    pub fn decode(bytes: &[u8]) -> Result<State, String> {
        let mut r = Reader { b: bytes, at: 0 };
        let v3 = match r.take(8)? {
            m if m == MAGIC => false,
            m if m == MAGIC_V3 => true,
            _ => return Err("bad magic (not a washboard-dem checkpoint)".into()),
        };
        let mut s = State {
            t_s: r.f64()?,
            step: r.u64()?,
            dt_s: r.f64()?,
            id: r.u32s()?,
            ..State::default()
        };
        s.x_m = r.f64s()?;
        s.y_m = r.f64s()?;
        s.vx_m_s = r.f64s()?;
        s.vy_m_s = r.f64s()?;
        s.omega_rad_s = r.f64s()?;
        s.radius_m = r.f64s()?;
        s.mass_kg = r.f64s()?;
        s.fixed = r.bools()?;
        s.imposed_vx_m_s = r
            .f64s()?
            .into_iter()
            .map(|v| if v.is_nan() { None } else { Some(v) })
            .collect();
        s.rotation_locked = r.bools()?;
        s.fx_n = r.f64s()?;
        s.fy_n = r.f64s()?;
        s.torque_n_m = r.f64s()?;
        s.floor_xi_m = r.f64s()?;
        s.ceiling_xi_m = r.f64s()?;
        s.vx_half_m_s = r.f64s()?;
        s.vy_half_m_s = r.f64s()?;
        s.omega_half_rad_s = r.f64s()?;
        s.contact_i = r.u32s()?;
        s.contact_j = r.u32s()?;
        s.contact_xi_m = r.f64s()?;
        s.frozen = r.bools()?;
        if !v3 {
            s.square_side_m = r.f64s()?;
        }
        if r.at < bytes.len() {
            s.vertical_held = r.bools()?;
        }
        if r.at != bytes.len() {
            return Err(format!("{} trailing bytes", bytes.len() - r.at));
        }
        s.check_lengths()?;
        Ok(s)
    }

    /// The same physical state with its bodies stored in another order:
    /// entry `k` of every per-body vector is the old entry `order[k]`
    /// (optional vectors that are empty stay empty; the contact list is by
    /// id and unchanged). For tests and benchmarks of the engine's storage
    /// order; a [`crate::Simulation`] needs the big bodies last.
    pub fn reordered(&self, order: &[usize]) -> Result<State, String> {
        let n = self.len();
        let mut seen = vec![false; n];
        for &k in order {
            match seen.get_mut(k) {
                Some(s) if !*s => *s = true,
                _ => return Err(format!("order is not a permutation of 0..{n}")),
            }
        }
        if order.len() != n {
            return Err(format!("order has {} entries, the state {n}", order.len()));
        }
        fn take<T: Copy>(v: &[T], order: &[usize]) -> Vec<T> {
            if v.is_empty() {
                Vec::new()
            } else {
                order.iter().map(|&k| v[k]).collect()
            }
        }
        Ok(State {
            id: take(&self.id, order),
            x_m: take(&self.x_m, order),
            y_m: take(&self.y_m, order),
            vx_m_s: take(&self.vx_m_s, order),
            vy_m_s: take(&self.vy_m_s, order),
            omega_rad_s: take(&self.omega_rad_s, order),
            radius_m: take(&self.radius_m, order),
            mass_kg: take(&self.mass_kg, order),
            fixed: take(&self.fixed, order),
            imposed_vx_m_s: take(&self.imposed_vx_m_s, order),
            vertical_held: take(&self.vertical_held, order),
            rotation_locked: take(&self.rotation_locked, order),
            fx_n: take(&self.fx_n, order),
            fy_n: take(&self.fy_n, order),
            torque_n_m: take(&self.torque_n_m, order),
            floor_xi_m: take(&self.floor_xi_m, order),
            ceiling_xi_m: take(&self.ceiling_xi_m, order),
            vx_half_m_s: take(&self.vx_half_m_s, order),
            vy_half_m_s: take(&self.vy_half_m_s, order),
            omega_half_rad_s: take(&self.omega_half_rad_s, order),
            frozen: take(&self.frozen, order),
            square_side_m: take(&self.square_side_m, order),
            t_s: self.t_s,
            step: self.step,
            dt_s: self.dt_s,
            contact_i: self.contact_i.clone(),
            contact_j: self.contact_j.clone(),
            contact_xi_m: self.contact_xi_m.clone(),
        })
    }

    /// Checks that all per-body vectors have the same length.
    pub fn check_lengths(&self) -> Result<(), String> {
        let n = self.id.len();
        let lens = [
            ("x_m", self.x_m.len()),
            ("y_m", self.y_m.len()),
            ("vx_m_s", self.vx_m_s.len()),
            ("vy_m_s", self.vy_m_s.len()),
            ("omega_rad_s", self.omega_rad_s.len()),
            ("radius_m", self.radius_m.len()),
            ("mass_kg", self.mass_kg.len()),
            ("fixed", self.fixed.len()),
            ("imposed_vx_m_s", self.imposed_vx_m_s.len()),
            ("rotation_locked", self.rotation_locked.len()),
            ("fx_n", self.fx_n.len()),
            ("fy_n", self.fy_n.len()),
            ("torque_n_m", self.torque_n_m.len()),
            ("floor_xi_m", self.floor_xi_m.len()),
            ("ceiling_xi_m", self.ceiling_xi_m.len()),
        ];
        for (name, l) in lens {
            if l != n {
                return Err(format!("field {name} has {l} entries, id has {n}"));
            }
        }
        for (name, l) in [
            ("vx_half_m_s", self.vx_half_m_s.len()),
            ("vy_half_m_s", self.vy_half_m_s.len()),
            ("omega_half_rad_s", self.omega_half_rad_s.len()),
        ] {
            if l != 0 && l != n {
                return Err(format!("field {name} has {l} entries, id has {n}"));
            }
        }
        for (name, l) in [
            ("frozen", self.frozen.len()),
            ("vertical_held", self.vertical_held.len()),
        ] {
            if l != 0 && l != n {
                return Err(format!("field {name} has {l} entries, id has {n}"));
            }
        }
        if !self.square_side_m.is_empty() && self.square_side_m.len() != n {
            return Err(format!(
                "field square_side_m has {} entries, id has {n}",
                self.square_side_m.len()
            ));
        }
        let m = self.contact_i.len();
        if self.contact_j.len() != m || self.contact_xi_m.len() != m {
            return Err("contact history vectors differ in length".into());
        }
        Ok(())
    }
}

fn put_len(b: &mut Vec<u8>, n: usize) {
    b.extend_from_slice(&(n as u64).to_le_bytes());
}
fn put_f64s(b: &mut Vec<u8>, v: &[f64]) {
    put_len(b, v.len());
    for x in v {
        b.extend_from_slice(&x.to_le_bytes());
    }
}
fn put_u32s(b: &mut Vec<u8>, v: &[u32]) {
    put_len(b, v.len());
    for x in v {
        b.extend_from_slice(&x.to_le_bytes());
    }
}
fn put_bools(b: &mut Vec<u8>, v: &[bool]) {
    put_len(b, v.len());
    b.extend(v.iter().map(|&x| x as u8));
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.b.len())
            .ok_or_else(|| format!("truncated at byte {}", self.at))?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn arr<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let s = self.take(N)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.arr()?))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.arr()?))
    }
    fn len(&mut self, elem: usize) -> Result<usize, String> {
        let n = self.u64()?;
        let n = usize::try_from(n).map_err(|_| "length overflow".to_string())?;
        if n.saturating_mul(elem) > self.b.len() - self.at {
            return Err(format!(
                "vector of {n} entries at byte {} is truncated",
                self.at
            ));
        }
        Ok(n)
    }
    fn f64s(&mut self) -> Result<Vec<f64>, String> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    fn u32s(&mut self) -> Result<Vec<u32>, String> {
        let n = self.len(4)?;
        (0..n)
            .map(|_| Ok(u32::from_le_bytes(self.arr()?)))
            .collect()
    }
    fn bools(&mut self) -> Result<Vec<bool>, String> {
        let n = self.len(1)?;
        Ok(self.take(n)?.iter().map(|&x| x != 0).collect())
    }
}
