//! Sampled signals on the trial's time grid.
//!
//! Layout: one contiguous row of `dof` values per sample (sample-major), so
//! `signal.sample(k)` is a plain `&[f64]` that feeds straight into the
//! dynamics algorithms, and a robot driver can copy a row out without
//! strides. Shapes are never squeezed: a one-joint signal is still
//! `samples × 1`.

use crate::error::{Error, Result};

/// Largest number of intervals a [`TimeGrid`] accepts: 10⁷ (2.8 h at
/// 1 kHz), so that every buffer sized from a grid is bounded.
pub const MAX_INTERVALS: usize = 10_000_000;

/// Largest number of values (`samples · dof`) one preallocated signal of a
/// trial may hold: 5·10⁷ (400 MB), e.g. a 10⁷-interval grid on 4 joints.
pub const MAX_SIGNAL_VALUES: usize = 50_000_000;

/// The trial's sample grid: `t_k = k·h`, `k = 0 … N`, `T = N·h`.
///
/// There are `N + 1` samples and `N` input intervals; the input `u[k]` is held
/// on `[t_k, t_{k+1})`. The fields are private so that every grid is a
/// checked one (`h > 0` finite, `1 ≤ N ≤` [`MAX_INTERVALS`]):
///
/// ```compile_fail
/// // Only TimeGrid::new / from_duration build a grid.
/// let g = coilc::TimeGrid { h: 1e-3, intervals: 0 };
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeGrid {
    pub(crate) h: f64,
    pub(crate) intervals: usize,
}

impl TimeGrid {
    /// A grid of `intervals` steps of `h` seconds; refuses `h ≤ 0`, a
    /// non-finite `h`, zero intervals, more than [`MAX_INTERVALS`], or a
    /// duration `N·h` that is not finite.
    pub fn new(h: f64, intervals: usize) -> Result<Self> {
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::InvalidParameter {
                name: "h".into(),
                reason: format!("the sample step must be positive and finite, got {h}"),
            });
        }
        if intervals == 0 {
            return Err(Error::InvalidParameter {
                name: "intervals".into(),
                reason: "a trial needs at least one sample interval".into(),
            });
        }
        if intervals > MAX_INTERVALS {
            return Err(Error::InvalidParameter {
                name: "intervals".into(),
                reason: format!("{intervals} intervals is more than the {MAX_INTERVALS} allowed"),
            });
        }
        if !(intervals as f64 * h).is_finite() {
            return Err(Error::InvalidParameter {
                name: "h".into(),
                reason: format!("{intervals} steps of {h} s do not give a finite duration"),
            });
        }
        Ok(Self { h, intervals })
    }

    /// The grid that covers `[0, duration]` with step `h`; `duration` must be
    /// a whole number of steps (to 1e-9 relative) and at most
    /// [`MAX_INTERVALS`] steps.
    pub fn from_duration(h: f64, duration: f64) -> Result<Self> {
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::InvalidParameter {
                name: "h".into(),
                reason: format!("the sample step must be positive and finite, got {h}"),
            });
        }
        let n = (duration / h).round();
        if !(duration.is_finite() && duration > 0.0) || ((n * h - duration).abs() > 1e-9 * duration)
        {
            return Err(Error::InvalidParameter {
                name: "duration".into(),
                reason: format!("{duration} s is not a positive whole number of {h} s steps"),
            });
        }
        // Compared as floats before the cast: `n` may be far beyond usize.
        if n.is_nan() || n > MAX_INTERVALS as f64 {
            return Err(Error::InvalidParameter {
                name: "duration".into(),
                reason: format!(
                    "{duration} s is {n:e} steps of {h} s, more than the {MAX_INTERVALS} allowed"
                ),
            });
        }
        Self::new(h, n as usize)
    }

    /// Sample step `h`, s.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Number of intervals `N` (the grid has `N + 1` samples).
    pub fn intervals(&self) -> usize {
        self.intervals
    }

    /// Number of samples, `N + 1`.
    pub fn samples(&self) -> usize {
        self.intervals + 1
    }

    /// Trial duration `T = N·h`, s.
    pub fn duration(&self) -> f64 {
        self.intervals as f64 * self.h
    }

    /// Time of sample `k`, `k·h`, s.
    pub fn time(&self, k: usize) -> f64 {
        k as f64 * self.h
    }
}

/// A sampled vector signal: `samples` rows of `dof` values.
#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    dof: usize,
    data: Vec<f64>,
}

impl Signal {
    /// `samples × dof` zeros. Like `vec!`, panics if `samples · dof`
    /// overflows or cannot be allocated: the library sizes its own signals
    /// from checked grids (`≤` [`MAX_SIGNAL_VALUES`] values), so only a
    /// caller's own huge request can get there.
    pub fn zeros(samples: usize, dof: usize) -> Self {
        Self {
            dof,
            // Checked in release builds too: a wrapped size would index out of bounds later.
            data: vec![
                0.0;
                samples
                    .checked_mul(dof)
                    .expect("signal size overflows usize")
            ],
        }
    }

    /// Wraps sample-major data (`data[k·dof + j]` is joint `j` at sample `k`);
    /// `data.len()` must be a multiple of `dof`.
    pub fn from_vec(dof: usize, data: Vec<f64>) -> Result<Self> {
        if dof == 0 || !data.len().is_multiple_of(dof) {
            return Err(Error::DimensionMismatch {
                argument: "signal data",
                expected: dof.max(1) * (data.len() / dof.max(1) + 1),
                found: data.len(),
            });
        }
        Ok(Self { dof, data })
    }

    /// Builds a signal from a function of the sample index.
    pub fn from_fn(samples: usize, dof: usize, mut f: impl FnMut(usize, &mut [f64])) -> Self {
        let mut s = Self::zeros(samples, dof);
        for k in 0..samples {
            f(k, s.sample_mut(k));
        }
        s
    }

    /// Values per sample.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Number of samples.
    pub fn samples(&self) -> usize {
        self.data.len() / self.dof.max(1)
    }

    /// Row `k` (len `dof`).
    #[inline]
    pub fn sample(&self, k: usize) -> &[f64] {
        &self.data[k * self.dof..(k + 1) * self.dof]
    }

    /// Mutable row `k` (len `dof`).
    #[inline]
    pub fn sample_mut(&mut self, k: usize) -> &mut [f64] {
        &mut self.data[k * self.dof..(k + 1) * self.dof]
    }

    /// Value of component `j` at sample `k`.
    #[inline]
    pub fn get(&self, k: usize, j: usize) -> f64 {
        self.data[k * self.dof + j]
    }

    /// All values, sample-major.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// All values, sample-major, mutable.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data
    }

    /// Component `j` over all samples (allocates; for plots and reports).
    pub fn component(&self, j: usize) -> Vec<f64> {
        (0..self.samples()).map(|k| self.get(k, j)).collect()
    }
}

/// The desired motion on a [`TimeGrid`]: `q_d`, `q̇_d`, `q̈_d` at every
/// sample (rad, rad/s, rad/s²; m, m/s, m/s² for prismatic joints). Built
/// by [`Reference::new`]; the fields are private so the signals always fit
/// the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    grid: TimeGrid,
    q: Signal,
    qd: Signal,
    qdd: Signal,
}

impl Reference {
    /// The grid the reference is sampled on.
    pub fn grid(&self) -> TimeGrid {
        self.grid
    }

    /// Desired positions, `N + 1` samples × `dof`, rad.
    pub fn q(&self) -> &Signal {
        &self.q
    }

    /// Desired velocities, `N + 1` samples × `dof`, rad/s.
    pub fn qd(&self) -> &Signal {
        &self.qd
    }

    /// Desired accelerations, `N + 1` samples × `dof`, rad/s².
    pub fn qdd(&self) -> &Signal {
        &self.qdd
    }

    /// Checks shapes and finiteness: every signal has `grid.samples()` rows
    /// of the same width (≥ 1 joint); a non-finite value is refused naming
    /// the signal, sample and joint.
    pub fn new(grid: TimeGrid, q: Signal, qd: Signal, qdd: Signal) -> Result<Self> {
        let n = grid.samples();
        if q.dof() == 0 {
            return Err(Error::DimensionMismatch {
                argument: "reference q joints",
                expected: 1,
                found: 0,
            });
        }
        for (name, s) in [
            ("reference q", &q),
            ("reference qd", &qd),
            ("reference qdd", &qdd),
        ] {
            if s.samples() != n {
                return Err(Error::DimensionMismatch {
                    argument: name,
                    expected: n,
                    found: s.samples(),
                });
            }
            if s.dof() != q.dof() {
                return Err(Error::DimensionMismatch {
                    argument: name,
                    expected: q.dof(),
                    found: s.dof(),
                });
            }
            if let Some(i) = s.as_slice().iter().position(|v| !v.is_finite()) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    reason: format!(
                        "not finite at sample {} joint {}",
                        i / s.dof(),
                        i % s.dof() + 1
                    ),
                });
            }
        }
        Ok(Self { grid, q, qd, qdd })
    }

    /// Number of outputs (joints).
    pub fn dof(&self) -> usize {
        self.q.dof()
    }

    /// Desired position and velocity at an arbitrary `t ∈ [0, T]` by cubic
    /// Hermite interpolation between the neighbouring samples (exact for
    /// cubics; error O(h⁴) otherwise). Used to evaluate stop rules inside a
    /// sample step. Writes `min(dof, len)` outputs (NaN for a NaN `t`);
    /// allocation-free.
    pub fn interpolate(&self, t: f64, q_out: &mut [f64], qd_out: &mut [f64]) {
        let h = self.grid.h;
        let n = self.grid.intervals;
        let x = (t / h).clamp(0.0, n as f64);
        let k = (x.floor() as usize).min(n - 1);
        let s = x - k as f64;
        let (q0, q1) = (self.q.sample(k), self.q.sample(k + 1));
        let (v0, v1) = (self.qd.sample(k), self.qd.sample(k + 1));
        let s2 = s * s;
        let s3 = s2 * s;
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        // Derivatives of the basis with respect to s (divide by h for d/dt).
        let d00 = 6.0 * s2 - 6.0 * s;
        let d10 = 3.0 * s2 - 4.0 * s + 1.0;
        let d01 = -6.0 * s2 + 6.0 * s;
        let d11 = 3.0 * s2 - 2.0 * s;
        for j in 0..self.dof().min(q_out.len()).min(qd_out.len()) {
            q_out[j] = h00 * q0[j] + h10 * h * v0[j] + h01 * q1[j] + h11 * h * v1[j];
            qd_out[j] = (d00 * q0[j] + d01 * q1[j]) / h + d10 * v0[j] + d11 * v1[j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_is_exact_for_cubics() {
        let grid = TimeGrid::new(0.1, 10).unwrap();
        let f = |t: f64| 1.0 + 2.0 * t - 3.0 * t * t + 0.5 * t * t * t;
        let df = |t: f64| 2.0 - 6.0 * t + 1.5 * t * t;
        let q = Signal::from_fn(11, 1, |k, r| r[0] = f(grid.time(k)));
        let qd = Signal::from_fn(11, 1, |k, r| r[0] = df(grid.time(k)));
        let qdd = Signal::zeros(11, 1);
        let r = Reference::new(grid, q, qd, qdd).unwrap();
        let (mut a, mut b) = ([0.0], [0.0]);
        for &t in &[0.0, 0.03, 0.55, 0.999, 1.0] {
            r.interpolate(t, &mut a, &mut b);
            assert!((a[0] - f(t)).abs() < 1e-12, "q at {t}");
            assert!((b[0] - df(t)).abs() < 1e-11, "qd at {t}");
        }
    }

    #[test]
    fn grid_rejects_bad_step() {
        assert!(TimeGrid::new(0.0, 10).is_err());
        assert!(TimeGrid::new(f64::NAN, 10).is_err());
        assert!(TimeGrid::from_duration(0.001, 2.0005).is_err());
        assert_eq!(
            TimeGrid::from_duration(0.001, 2.0).unwrap().intervals(),
            2000
        );
    }
}
