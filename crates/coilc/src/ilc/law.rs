//! The one learning update law shared by all three methods (docs/discrete-time.md,
//! paper eqs. 2, 8, 14), applied in place between trials.
//!
//! ```text
//! u_{l+1}[k] = (1 − γ) u_l[k] + γ u_0[k] + u*[k],        k = 0 … N−1
//! u*[k]      = W(q_l[k+lead]) · s[k+lead]   if k + lead ≤ K,   else 0
//! ```
//!
//! `K` is the last grid sample of the trial (`t_K ≤ S_l`), `s` the learning
//! signal ([`LearningSignal`]), `W` the weighting ([`Weighting`]). Then the
//! optional zero-phase [`QFilter`] runs over the executed range `0 … K`, and
//! the optional torque clamp limits the whole input.

use crate::error::{check_vec, Error, Result};
use crate::ilc::record::{StopReason, TrialRecord};
use crate::signal::{Reference, Signal, TimeGrid};
use crate::{crba, Data, Model};

/// The learning signal `s[k]` (per joint, `⊙` the element-wise product).
/// Gains have one entry per joint. Serialised as `{"kind": "pd", "gp":
/// […], "gd": […]}`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LearningSignal {
    /// D-type, the paper's literal form: `s = Γ_d ⊙ (q̇_d − q̇)`;
    /// `gd` in 1/s (so `s` is rad/s² — an acceleration — before weighting).
    D {
        /// `Γ_d`, per joint.
        gd: Vec<f64>,
    },
    /// PD-type: `s = Γ_p ⊙ (q_d − q) + Γ_d ⊙ (q̇_d − q̇)`; `gp` in 1/s²,
    /// `gd` in 1/s. P-type is `gd = 0`.
    Pd {
        /// `Γ_p`, per joint.
        gp: Vec<f64>,
        /// `Γ_d`, per joint.
        gd: Vec<f64>,
    },
    /// Acceleration error (the Heinzinger/Arimoto reading with velocity output):
    /// `s = Γ_a ⊙ (q̈_d − q̈)` with `q̈` from `record.qdd` (at `t_k⁺`);
    /// `ga` dimensionless.
    Acceleration {
        /// `Γ_a`, per joint.
        ga: Vec<f64>,
    },
}

impl LearningSignal {
    /// `"d"`, `"pd"` or `"acceleration"`.
    pub fn name(&self) -> &'static str {
        match self {
            LearningSignal::D { .. } => "d",
            LearningSignal::Pd { .. } => "pd",
            LearningSignal::Acceleration { .. } => "acceleration",
        }
    }
}

/// The weighting `W` of the learning signal (`"constant"`, `"model_based"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    /// `W = I`: `u* = s` (the gains carry the units).
    #[default]
    Constant,
    /// `W = M̂(q_l[k+lead])`, the estimated mass matrix (kg·m²): `u*` is a
    /// torque, N·m. Needs the estimate model in the [`LawWorkspace`].
    ModelBased,
}

/// Zero-phase low-pass Q-filter: a 2nd-order Butterworth (bilinear
/// transform with pre-warping, DC gain exactly 1) run forward and backward,
/// so the magnitude response is `|H(e^{jωh})|²` and the phase is zero. The
/// ends are extended by odd reflection (`2x₀ − x_i`) and each pass starts
/// from the filter's steady state for its first value, so a constant
/// passes unchanged, edges included (a straight line passes up to a
/// start-up transient that decays over the padding).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QFilter {
    /// −3 dB frequency of one pass, Hz; `0 < cutoff_hz < 1/(2h)`.
    pub cutoff_hz: f64,
}

impl QFilter {
    /// The zero-phase filter's real gain `|H(e^{jωh})|²` at `omega` (rad/s)
    /// for step `h` (s), the forward–backward Butterworth of
    /// [`LearningLaw::update`] away from the trial's ends (1 at DC, ½ at
    /// the cutoff).
    pub fn gain(&self, omega: f64, h: f64) -> f64 {
        let b = Biquad::butterworth(self.cutoff_hz, h);
        let z = nalgebra::Complex::new(0.0, -omega * h).exp(); // z⁻¹
        let num = b.b[0] + z * b.b[1] + z * z * b.b[2];
        let den = 1.0 + z * b.a[0] + z * z * b.a[1];
        (num / den).norm_sqr()
    }
}

/// What the updated input is on `(S_l, T]`, where the trial did not run
/// (`"keep"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AfterStop {
    /// As the paper (eqs. 8, 14): `u* = 0` there, so the input becomes
    /// `(1 − γ) u_l + γ u_0` (unchanged with `γ = 0`).
    #[default]
    Keep,
    /// Hold the last learned correction: every sample past the last one the
    /// trial could learn (`k > K − lead`) gets the correction `u*` of that
    /// sample too, `u ← (1 − γ) u + γ u_0 + u*[K − lead]`, so the input past
    /// the stop moves with the input before it instead of staying behind.
    HoldCorrection,
    /// Continue the updated input's last learned value to `T`:
    /// `u_{l+1}[k] = u_{l+1}[K − lead]` for `k > K − lead` (no step at the
    /// stop).
    HoldInput,
}

/// The learning update law (paper eqs. 2, 8, 14). Build with [`LearningLaw::new`] and
/// adjust the public fields; [`LearningLaw::validate`] checks them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningLaw {
    /// The learning signal and its gains.
    pub signal: LearningSignal,
    /// Constant or model-based weighting.
    pub weighting: Weighting,
    /// Forgetting/bias factor `γ ∈ [0, 1)`.
    pub gamma: f64,
    /// The signal at sample `k + lead` drives `u[k]` (default 1 for D/PD,
    /// 0 for the acceleration signal; see [`LearningLaw::new`]).
    pub lead: usize,
    /// Optional zero-phase low-pass on the updated input.
    pub q_filter: Option<QFilter>,
    /// Optional per-joint torque limits (N·m, > 0): after filtering, the
    /// input is clamped to `±limit` (no wind-up while saturated).
    pub torque_limit: Option<Vec<f64>>,
    /// The input on `(S_l, T]`.
    pub after_stop: AfterStop,
}

/// Largest accepted lead, samples.
pub const MAX_LEAD: usize = 1000;

impl LearningLaw {
    /// `signal` with the defaults: constant weighting, `γ = 0`, no
    /// Q-filter, no clamp, [`AfterStop::Keep`], and the lead that matches
    /// the signal's relative degree: 1 for D and PD (a torque held on
    /// `[t_k, t_{k+1})` first shows in `q̇` at `t_{k+1}`), 0 for the
    /// acceleration signal (`q̈(t_k⁺)` responds to `u[k]` at once — the
    /// relation paper eq. 3 and its diagnostic assume).
    pub fn new(signal: LearningSignal) -> Self {
        let lead = match signal {
            LearningSignal::Acceleration { .. } => 0,
            LearningSignal::D { .. } | LearningSignal::Pd { .. } => 1,
        };
        Self {
            signal,
            weighting: Weighting::Constant,
            gamma: 0.0,
            lead,
            q_filter: None,
            torque_limit: None,
            after_stop: AfterStop::Keep,
        }
    }

    /// Checks the fields for a system with `dof` joints; the error names the
    /// field (`gd`, `gp`, `ga`, `gamma`, `q_filter.cutoff_hz`,
    /// `torque_limit`). The Q-filter's limits (1/T, Nyquist) are checked by
    /// [`LawWorkspace::new`], which knows the step.
    pub fn validate(&self, dof: usize) -> Result<()> {
        match &self.signal {
            LearningSignal::D { gd } => check_vec("gd", gd, dof)?,
            LearningSignal::Pd { gp, gd } => {
                check_vec("gp", gp, dof)?;
                check_vec("gd", gd, dof)?;
            }
            LearningSignal::Acceleration { ga } => check_vec("ga", ga, dof)?,
        }
        // A lead is a few samples (docs/discrete-time.md); a huge one would overflow the
        // sample index `k + lead`.
        if self.lead > MAX_LEAD {
            return Err(Error::InvalidParameter {
                name: "lead".into(),
                reason: format!("{} samples is more than the {MAX_LEAD} allowed", self.lead),
            });
        }
        if !(self.gamma.is_finite() && (0.0..1.0).contains(&self.gamma)) {
            return Err(Error::InvalidParameter {
                name: "gamma".into(),
                reason: format!(
                    "the forgetting factor must lie in [0, 1), got {}",
                    self.gamma
                ),
            });
        }
        if let Some(f) = self.q_filter {
            if !(f.cutoff_hz.is_finite() && f.cutoff_hz > 0.0) {
                return Err(Error::InvalidParameter {
                    name: "q_filter.cutoff_hz".into(),
                    reason: format!(
                        "the cutoff must be positive and finite, got {}",
                        f.cutoff_hz
                    ),
                });
            }
        }
        if let Some(lim) = &self.torque_limit {
            check_vec("torque_limit", lim, dof)?;
            if let Some(j) = lim.iter().position(|v| *v <= 0.0) {
                return Err(Error::InvalidParameter {
                    name: "torque_limit".into(),
                    reason: format!(
                        "joint {}: the limit must be positive, got {}",
                        j + 1,
                        lim[j]
                    ),
                });
            }
        }
        Ok(())
    }

    /// One update, in place: `u ← (1 − γ) u + γ u_0 + u*` (see the module
    /// docs), then the Q-filter over samples `0 … min(K, N−1)`, then the
    /// clamp.
    ///
    /// - `record`: the trial just run, on `reference.grid`; only its grid
    ///   rows `0 … K` (`K = record.grid_rows() − 1`) are used, not the stop
    ///   row. `q`, `q̇`, `q̈` in rad, rad/s, rad/s².
    /// - `reference`: `q_d`, `q̇_d`, `q̈_d` (`N + 1` samples).
    /// - `u0`: the initial feedforward `u_0`, `N × dof`.
    /// - `u`: the input `u_l` of the trial on entry, `u_{l+1}` on return,
    ///   `N × dof` (N·m with model-based weighting).
    /// - `ws`: built by [`LawWorkspace::new`] for this law and grid.
    ///
    /// A non-finite value in `u0` or `u` is refused before anything
    /// changes ([`Error::NonFiniteSample`] names it), as is a learning
    /// signal that overflows, or an updated input that overflows
    /// ([`Error::NonFiniteSample`] with argument `"updated input"`).
    /// Allocation-free except on the error path. On error `u` may be partly
    /// updated ([`crate::robot::Session`] rolls it back).
    pub fn update(
        &self,
        record: &TrialRecord,
        reference: &Reference,
        u0: &Signal,
        u: &mut Signal,
        ws: &mut LawWorkspace,
    ) -> Result<()> {
        self.check_update_args(record, reference, u0, u, ws)?;
        let dof = reference.dof();
        let n = reference.grid().intervals;
        // K ≤ N: `TrialRecord::push` keeps grid rows within the grid.
        let last = (record.grid_rows() - 1).min(n);
        let g = self.gamma;
        // The last input sample the trial's signal reaches, if any.
        let last_learned = last.checked_sub(self.lead);

        for k in 0..n {
            let i = k + self.lead;
            let active = i <= last;
            if active {
                self.signal_at(record, reference, i, &mut ws.s);
                match (&self.weighting, ws.estimate.as_mut()) {
                    (Weighting::Constant, _) => ws.ustar.copy_from_slice(&ws.s),
                    (Weighting::ModelBased, Some(est)) => {
                        est.weigh(record.q().sample(i), &ws.s, &mut ws.ustar)?
                    }
                    (Weighting::ModelBased, None) => {
                        return Err(Error::InvalidParameter {
                            name: "weighting".into(),
                            reason: "model-based weighting needs a workspace built with the \
                                     estimate model"
                                .into(),
                        })
                    }
                }
                if let Some(joint) = ws.ustar.iter().position(|v| !v.is_finite()) {
                    return Err(Error::NonFiniteSample {
                        argument: "learning signal",
                        sample: i,
                        joint,
                    });
                }
            }
            let (uk, u0k) = (u.sample_mut(k), u0.sample(k));
            for j in 0..dof {
                // Samples run in order, so past the stop `ws.ustar` still
                // holds the correction of the last learned sample.
                let learned = match (active, self.after_stop) {
                    (true, _) => ws.ustar[j],
                    (false, AfterStop::HoldCorrection) if last_learned.is_some() => ws.ustar[j],
                    (false, _) => 0.0,
                };
                uk[j] = (1.0 - g) * uk[j] + g * u0k[j] + learned;
            }
        }

        if let (AfterStop::HoldInput, Some(kl)) = (self.after_stop, last_learned) {
            if kl + 1 < n {
                ws.s.copy_from_slice(u.sample(kl));
                for k in kl + 1..n {
                    u.sample_mut(k).copy_from_slice(&ws.s);
                }
            }
        }

        if let Some(c) = ws.filter {
            let m = last.min(n - 1) + 1; // executed input samples 0 … min(K, N−1)
                                         // All joints at once, row by row: the joints' recursions are
                                         // independent, so interleaving them hides the latency of each
                                         // one's chain (the arithmetic per joint is the column-wise one).
            c.filtfilt_rows(
                &mut u.as_mut_slice()[..m * dof],
                dof,
                &mut ws.padded,
                ws.pad,
                &mut ws.column,
            );
        }

        if let Some(lim) = &self.torque_limit {
            for k in 0..n {
                for (v, l) in u.sample_mut(k).iter_mut().zip(lim) {
                    *v = v.clamp(-l, *l);
                }
            }
        }
        // Postcondition: the input handed to the robot is finite. Finite
        // corrections can still overflow when added to a large input
        // (`1e308 + 1e308 = ∞`), and the Q-filter can spread one.
        if let Some(i) = u.as_slice().iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteSample {
                argument: "updated input",
                sample: i / dof,
                joint: i % dof,
            });
        }
        Ok(())
    }

    /// The checks [`LearningLaw::update`] makes before it touches `u`: the
    /// law, the workspace built for it, shapes of the record and inputs,
    /// finite inputs, and a record with at least one grid row.
    fn check_update_args(
        &self,
        record: &TrialRecord,
        reference: &Reference,
        u0: &Signal,
        u: &Signal,
        ws: &LawWorkspace,
    ) -> Result<()> {
        let dof = reference.dof();
        let n = reference.grid().intervals;
        self.validate(dof)?;
        if ws.cutoff_hz != self.q_filter.map(|f| f.cutoff_hz) || ws.h != reference.grid().h {
            return Err(Error::InvalidParameter {
                name: "workspace".into(),
                reason: "built for a different Q-filter or step; rebuild it for this law".into(),
            });
        }
        if ws.dof != dof || ws.intervals != n {
            return Err(Error::InvalidParameter {
                name: "workspace".into(),
                reason: format!(
                    "built for {} joints and {} intervals, the reference has {dof} and {n}",
                    ws.dof, ws.intervals
                ),
            });
        }
        if record.dof() != dof {
            return Err(Error::DimensionMismatch {
                argument: "record",
                expected: dof,
                found: record.dof(),
            });
        }
        if record.grid() != reference.grid() {
            return Err(Error::InvalidParameter {
                name: "record".into(),
                reason: "the record's grid differs from the reference's".into(),
            });
        }
        for (name, s) in [("u0", u0), ("u", u)] {
            if s.dof() != dof {
                return Err(Error::DimensionMismatch {
                    argument: name,
                    expected: dof,
                    found: s.dof(),
                });
            }
            if s.samples() != n {
                return Err(Error::DimensionMismatch {
                    argument: name,
                    expected: n,
                    found: s.samples(),
                });
            }
        }
        for (argument, s) in [("u0", u0), ("u", u)] {
            if let Some(i) = s.as_slice().iter().position(|v| !v.is_finite()) {
                return Err(Error::NonFiniteSample {
                    argument,
                    sample: i / dof,
                    joint: i % dof,
                });
            }
        }
        if record.grid_rows() == 0 {
            return Err(Error::InvalidParameter {
                name: "record".into(),
                reason: "the trial recorded no grid sample".into(),
            });
        }
        Ok(())
    }

    /// `s[i]` into `out` (len `dof`).
    #[inline]
    fn signal_at(&self, r: &TrialRecord, d: &Reference, i: usize, out: &mut [f64]) {
        match &self.signal {
            LearningSignal::D { gd } => {
                let (vd, v) = (d.qd().sample(i), r.qd().sample(i));
                for j in 0..out.len() {
                    out[j] = gd[j] * (vd[j] - v[j]);
                }
            }
            LearningSignal::Pd { gp, gd } => {
                let (qd, q) = (d.q().sample(i), r.q().sample(i));
                let (vd, v) = (d.qd().sample(i), r.qd().sample(i));
                for j in 0..out.len() {
                    out[j] = gp[j] * (qd[j] - q[j]) + gd[j] * (vd[j] - v[j]);
                }
            }
            LearningSignal::Acceleration { ga } => {
                let (ad, a) = (d.qdd().sample(i), r.qdd().sample(i));
                for j in 0..out.len() {
                    out[j] = ga[j] * (ad[j] - a[j]);
                }
            }
        }
    }
}

/// Biquad coefficients, direct form II transposed, `a0 = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
}

impl Biquad {
    /// 2nd-order Butterworth low-pass at `fc` Hz for step `h` s:
    /// `K = tan(π fc h)`, `b = K²(1, 2, 1)/D`, `a = (2(K²−1), 1 − √2K + K²)/D`,
    /// `D = 1 + √2K + K²`.
    fn butterworth(fc: f64, h: f64) -> Self {
        let k = (std::f64::consts::PI * fc * h).tan();
        let s2 = std::f64::consts::SQRT_2;
        let d = 1.0 + s2 * k + k * k;
        let b0 = k * k / d;
        Self {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) / d, (1.0 - s2 * k + k * k) / d],
        }
    }

    /// One pass over `x` in place, starting from the steady state for
    /// input `x[0]` (DC gain 1, so the output starts at `x[0]`). The
    /// single-column reference for [`Biquad::pass_rows`].
    #[cfg(test)]
    fn pass<'a>(&self, x: impl Iterator<Item = &'a mut f64>) {
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let mut z: Option<(f64, f64)> = None;
        for v in x {
            let xin = *v;
            let (z1, z2) = *z.get_or_insert_with(|| {
                let z2 = (b2 - a2) * xin;
                ((b1 - a1) * xin + z2, z2)
            });
            let y = b0 * xin + z1;
            z = Some((b1 * xin - a1 * y + z2, b2 * xin - a2 * y));
            *v = y;
        }
    }

    /// [`Biquad::filtfilt`] of every column of the sample-major `x`
    /// (`m × dof`) at once; `buf` has room for `(m + 2·pad)·dof` values,
    /// `state` for `2·dof`. Per column the same operations in the same
    /// order as `filtfilt`, so the results are identical.
    fn filtfilt_rows(
        &self,
        x: &mut [f64],
        dof: usize,
        buf: &mut [f64],
        pad: usize,
        state: &mut [f64],
    ) {
        let n = x.len() / dof;
        if n < 2 {
            return;
        }
        let p = pad.min(n - 1);
        let ext = &mut buf[..(n + 2 * p) * dof];
        for i in 0..p {
            for j in 0..dof {
                ext[i * dof + j] = 2.0 * x[j] - x[(p - i) * dof + j];
                ext[(p + n + i) * dof + j] = 2.0 * x[(n - 1) * dof + j] - x[(n - 2 - i) * dof + j];
            }
        }
        ext[p * dof..(p + n) * dof].copy_from_slice(x);
        let rows = n + 2 * p;
        let (z1, z2) = state[..2 * dof].split_at_mut(dof);
        self.pass_rows(ext, dof, z1, z2, 0..rows);
        self.pass_rows(ext, dof, z1, z2, (0..rows).rev());
        x.copy_from_slice(&ext[p * dof..(p + n) * dof]);
    }

    /// One pass over the rows of `ext` in the order `order`, every column
    /// started from the steady state for its first value (as `pass`).
    #[inline]
    fn pass_rows(
        &self,
        ext: &mut [f64],
        dof: usize,
        z1: &mut [f64],
        z2: &mut [f64],
        mut order: impl Iterator<Item = usize>,
    ) {
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let Some(first) = order.next() else {
            return;
        };
        let row = &mut ext[first * dof..(first + 1) * dof];
        for j in 0..dof {
            let xin = row[j];
            let s2 = (b2 - a2) * xin;
            let s1 = (b1 - a1) * xin + s2;
            let y = b0 * xin + s1;
            z1[j] = b1 * xin - a1 * y + s2;
            z2[j] = b2 * xin - a2 * y;
            row[j] = y;
        }
        for r in order {
            let row = &mut ext[r * dof..(r + 1) * dof];
            for j in 0..dof {
                let xin = row[j];
                let y = b0 * xin + z1[j];
                z1[j] = b1 * xin - a1 * y + z2[j];
                z2[j] = b2 * xin - a2 * y;
                row[j] = y;
            }
        }
    }

    /// Forward–backward filtering of `x` with odd-reflection padding of up
    /// to `pad` samples each side; `buf` has room for `x.len() + 2·pad`.
    #[cfg(test)]
    fn filtfilt(&self, x: &mut [f64], buf: &mut [f64], pad: usize) {
        let n = x.len();
        if n < 2 {
            return;
        }
        let p = pad.min(n - 1);
        let ext = &mut buf[..n + 2 * p];
        for i in 0..p {
            ext[i] = 2.0 * x[0] - x[p - i];
            ext[p + n + i] = 2.0 * x[n - 1] - x[n - 2 - i];
        }
        ext[p..p + n].copy_from_slice(x);
        self.pass(ext.iter_mut());
        self.pass(ext.iter_mut().rev());
        x.copy_from_slice(&ext[p..p + n]);
    }
}

/// The estimate model used by [`Weighting::ModelBased`] and its workspace.
#[derive(Debug, Clone)]
struct Estimate {
    model: Model,
    data: Data,
}

impl Estimate {
    /// `out = M̂(q) s` (N·m), allocation-free.
    #[inline]
    fn weigh(&mut self, q: &[f64], s: &[f64], out: &mut [f64]) -> Result<()> {
        let m = crba(&self.model, &mut self.data, q)?;
        for (r, o) in out.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (c, sc) in s.iter().enumerate() {
                acc += m[(r, c)] * sc;
            }
            *o = acc;
        }
        Ok(())
    }
}

/// Preallocated scratch for [`LearningLaw::update`]: the learning signal
/// and `u*` of one sample, the Q-filter's state and padded buffer, and —
/// for model-based weighting — the estimate model and its `Data`.
#[derive(Debug, Clone)]
pub struct LawWorkspace {
    dof: usize,
    intervals: usize,
    h: f64,
    cutoff_hz: Option<f64>,
    s: Vec<f64>,
    ustar: Vec<f64>,
    filter: Option<Biquad>,
    pad: usize,
    column: Vec<f64>,
    padded: Vec<f64>,
    estimate: Option<Estimate>,
}

impl LawWorkspace {
    /// Scratch for `law` on `reference`'s grid and joints. Validates the law
    /// (including the Q-filter cutoff between `1/T` — one period within
    /// the trial, which bounds the padding by `N` samples each side — and
    /// the Nyquist frequency `1/(2h)`). Refuses [`Weighting::ModelBased`], which needs
    /// [`LawWorkspace::with_estimate`].
    pub fn new(law: &LearningLaw, reference: &Reference) -> Result<Self> {
        if law.weighting == Weighting::ModelBased {
            return Err(Error::InvalidParameter {
                name: "weighting".into(),
                reason: "model-based weighting needs the estimate model \
                         (LawWorkspace::with_estimate)"
                    .into(),
            });
        }
        Self::build(law, reference)
    }

    /// Scratch for `law` with the controller's estimate model `estimate`
    /// (cloned, with its own [`Data`]), used for `W = M̂(q)` when the law is
    /// [`Weighting::ModelBased`]. The model must have the reference's `dof`.
    pub fn with_estimate(
        law: &LearningLaw,
        reference: &Reference,
        estimate: &Model,
    ) -> Result<Self> {
        if estimate.dof() != reference.dof() {
            return Err(Error::DimensionMismatch {
                argument: "estimate model",
                expected: reference.dof(),
                found: estimate.dof(),
            });
        }
        let mut ws = Self::build(law, reference)?;
        ws.estimate = Some(Estimate {
            model: estimate.clone(),
            data: Data::new(estimate),
        });
        Ok(ws)
    }

    fn build(law: &LearningLaw, reference: &Reference) -> Result<Self> {
        let dof = reference.dof();
        law.validate(dof)?;
        let grid = reference.grid();
        let (filter, pad) = match law.q_filter {
            Some(f) => {
                check_nyquist(f, grid)?;
                // Pad by about one period of the cutoff (at least 9 samples,
                // the usual 3·(order + 1)), so the reflected start-up settles.
                // The period must fit in the trial: a longer one would ask
                // for padding beyond the signal (filtfilt reflects at most
                // N − 1 samples anyway) and is a filter that passes only DC.
                let period = 1.0 / (f.cutoff_hz * grid.h);
                if period.is_nan() || period > grid.intervals as f64 {
                    return Err(Error::InvalidParameter {
                        name: "q_filter.cutoff_hz".into(),
                        reason: format!(
                            "{} Hz has a period of {:.3e} s, longer than the {} s trial;                              the cutoff must be at least 1/T = {} Hz",
                            f.cutoff_hz,
                            1.0 / f.cutoff_hz,
                            grid.duration(),
                            1.0 / grid.duration()
                        ),
                    });
                }
                let pad = (period.ceil() as usize).max(9);
                (Some(Biquad::butterworth(f.cutoff_hz, grid.h)), pad)
            }
            None => (None, 0),
        };
        let n = grid.intervals;
        Ok(Self {
            dof,
            intervals: n,
            h: grid.h,
            cutoff_hz: law.q_filter.map(|f| f.cutoff_hz),
            s: vec![0.0; dof],
            ustar: vec![0.0; dof],
            filter,
            pad,
            column: vec![0.0; if filter.is_some() { 2 * dof } else { 0 }],
            padded: vec![
                0.0;
                if filter.is_some() {
                    (n + 2 * pad) * dof
                } else {
                    0
                }
            ],
            estimate: None,
        })
    }
}

fn check_nyquist(f: QFilter, grid: TimeGrid) -> Result<()> {
    let nyquist = 0.5 / grid.h;
    if f.cutoff_hz >= nyquist {
        return Err(Error::InvalidParameter {
            name: "q_filter.cutoff_hz".into(),
            reason: format!(
                "{} Hz is not below the Nyquist frequency {nyquist} Hz of the {} s step",
                f.cutoff_hz, grid.h
            ),
        });
    }
    Ok(())
}

/// Format version written into every learning-state file; bumped on
/// incompatible changes.
pub const LEARNING_STATE_VERSION: u32 = 1;

/// The `format` tag of a learning-state file.
const LEARNING_STATE_FORMAT: &str = "coilc-learning-state";

/// Largest input a state file may describe, values (`N·dof`): 100 M values
/// (800 MB) — far beyond any trial (a 60 s trial at 10 kHz on 12 joints is
/// 7.2 M), small enough that a corrupt size cannot ask for unbounded memory.
pub const MAX_STATE_VALUES: usize = 100_000_000;

/// What the learning-state history keeps of one trial: when and why it
/// ended and its largest tracking error.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialStop {
    stop_time_s: f64,
    #[serde(with = "reason_string")]
    stop_reason: StopReason,
    max_error_rad: f64,
}

impl TrialStop {
    /// `S_l`, when the trial ended, s.
    pub fn stop_time_s(&self) -> f64 {
        self.stop_time_s
    }

    /// Why the trial ended.
    pub fn stop_reason(&self) -> StopReason {
        self.stop_reason
    }

    /// `sup_t ‖e(t)‖₂` over the trial, rad.
    pub fn max_error_rad(&self) -> f64 {
        self.max_error_rad
    }
}

/// Serialises a [`StopReason`] as its report string (`position_max:5`).
mod reason_string {
    use crate::ilc::record::StopReason;

    pub fn serialize<S: serde::Serializer>(r: &StopReason, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(r)
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<StopReason, D::Error> {
        let text = <std::borrow::Cow<'de, str> as serde::Deserialize>::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// The learning state to persist after every trial, so learning survives a
/// restart of the controller: the input for the next trial, its index, the
/// law and grid it belongs to and the stop history.
///
/// [`LearningState::to_json`] writes a versioned JSON text
/// (`{"format": "coilc-learning-state", "version": 1, "trial", "dof", "h",
/// "intervals", "law", "u", "history"}`, `u` sample-major, `N·dof` values);
/// [`LearningState::from_json`] reads it back bit for bit and refuses other
/// versions, bad shapes and non-finite values. Writing the file atomically
/// (temporary name, fsync, rename) is the caller's job.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningState {
    format: String,
    version: u32,
    trial: usize,
    dof: usize,
    h: f64,
    intervals: usize,
    law: LearningLaw,
    u: Vec<f64>,
    history: Vec<TrialStop>,
}

/// Only the version, read first so that a file of another version is
/// refused by its version rather than by a shape it may not share.
#[derive(serde::Deserialize)]
struct VersionProbe {
    format: Option<String>,
    version: Option<u32>,
}

impl LearningState {
    /// The state after `trial` trials were learned from: `u` (`N × dof`,
    /// `N = grid.intervals()`, finite) is the input for trial `trial`
    /// (0-based), `law` the law that learned it (validated for `dof`).
    /// The history starts empty ([`LearningState::record_trial`]).
    pub fn new(trial: usize, u: &Signal, law: &LearningLaw, grid: TimeGrid) -> Result<Self> {
        let dof = u.dof();
        law.validate(dof)?;
        if u.samples() != grid.intervals {
            return Err(Error::DimensionMismatch {
                argument: "learning state u",
                expected: grid.intervals,
                found: u.samples(),
            });
        }
        check_finite_input("learning state u", u.as_slice(), dof)?;
        Ok(Self {
            format: LEARNING_STATE_FORMAT.into(),
            version: LEARNING_STATE_VERSION,
            trial,
            dof,
            h: grid.h,
            intervals: grid.intervals,
            law: law.clone(),
            u: u.as_slice().to_vec(),
            history: Vec::new(),
        })
    }

    /// Index of the trial this input is for (0-based): after trial `l` was
    /// learned from, `trial = l + 1`.
    pub fn trial(&self) -> usize {
        self.trial
    }

    /// Joints per input sample.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// The grid the input is sampled on (`N` intervals of `h` s).
    pub fn grid(&self) -> TimeGrid {
        // Checked when the state was built or read.
        TimeGrid {
            h: self.h,
            intervals: self.intervals,
        }
    }

    /// The law that learned the input.
    pub fn law(&self) -> &LearningLaw {
        &self.law
    }

    /// The learned input as a [`Signal`] (`N × dof`, N·m with model-based
    /// weighting), checked finite.
    pub fn input(&self) -> Result<Signal> {
        check_finite_input("learning state u", &self.u, self.dof)?;
        Signal::from_vec(self.dof, self.u.clone())
    }

    /// Replaces the input by `u` (`N × dof`, finite) for trial `trial`:
    /// the step after an update. The history is kept.
    pub fn set_input(&mut self, trial: usize, u: &Signal) -> Result<()> {
        if u.dof() != self.dof || u.samples() != self.intervals {
            return Err(Error::DimensionMismatch {
                argument: "learning state u",
                expected: self.intervals * self.dof,
                found: u.as_slice().len(),
            });
        }
        check_finite_input("learning state u", u.as_slice(), self.dof)?;
        self.trial = trial;
        self.u.clear();
        self.u.extend_from_slice(u.as_slice());
        Ok(())
    }

    /// Appends one trial's stop record: `S_l` (s), why it ended and
    /// `sup_t ‖e‖₂` (rad). A non-finite value is kept as given and makes
    /// [`LearningState::from_json`] refuse the file, naming the trial.
    pub fn record_trial(&mut self, stop_time_s: f64, stop_reason: StopReason, max_error_rad: f64) {
        self.history.push(TrialStop {
            stop_time_s,
            stop_reason,
            max_error_rad,
        });
    }

    /// The stop record of every trial learned from, trial 0 first.
    pub fn history(&self) -> &[TrialStop] {
        &self.history
    }

    /// Refuses a state from a different arm size, grid or law: the error
    /// names the difference (`dof`, `h`, `intervals`, or the law's field:
    /// `signal`, `gp`, `gd`, `ga`, `weighting`, `gamma`, `lead`, `q_filter`,
    /// `torque_limit`, `after_stop`) with both values.
    pub fn check_compatible(&self, law: &LearningLaw, grid: TimeGrid, dof: usize) -> Result<()> {
        let refuse = |what: &str, saved: String, now: String| {
            Err(Error::InvalidParameter {
                name: "learning state".into(),
                reason: format!(
                    "the saved state's {what} is {saved}, this run's is {now}; \
                     the state belongs to another arm, grid or law"
                ),
            })
        };
        if self.dof != dof {
            return refuse("dof (joints)", self.dof.to_string(), dof.to_string());
        }
        if self.h != grid.h {
            return refuse(
                "grid step h",
                format!("{} s", self.h),
                format!("{} s", grid.h),
            );
        }
        if self.intervals != grid.intervals {
            return refuse(
                "grid intervals",
                self.intervals.to_string(),
                grid.intervals.to_string(),
            );
        }
        if let Some((field, saved, now)) = law_difference(&self.law, law) {
            return refuse(&format!("law's {field}"), saved, now);
        }
        Ok(())
    }

    /// The state as versioned JSON text (floats written so that
    /// [`LearningState::from_json`] reads them back bit for bit).
    pub fn to_json(&self) -> String {
        // Serialising plain data to a string cannot fail: no maps with
        // non-string keys, no fallible custom serialisers.
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Reads the state file at `path` (written from
    /// [`LearningState::to_json`]; at most
    /// [`crate::persist::MAX_INPUT_BYTES`], UTF-8) with
    /// [`LearningState::from_json`]. Errors name the file.
    pub fn read_file(path: &std::path::Path) -> Result<Self> {
        let bad = |reason: String| Error::InvalidParameter {
            name: format!("learning state file {}", path.display()),
            reason,
        };
        let bytes = crate::persist::read_capped(path, crate::persist::MAX_INPUT_BYTES)
            .map_err(|e| bad(format!("cannot be read: {e}")))?;
        let text =
            std::str::from_utf8(&bytes).map_err(|e| bad(format!("is not UTF-8 text: {e}")))?;
        Self::from_json(text).map_err(|e| bad(e.to_string()))
    }

    /// Reads a state written by [`LearningState::to_json`]. Refuses
    /// another format or version, unknown or missing keys, a `u` whose
    /// length is not `intervals·dof`, a non-finite value (naming the sample
    /// and joint, or the trial of the history), a bad grid or law.
    pub fn from_json(text: &str) -> Result<Self> {
        let bad = |reason: String| Error::InvalidParameter {
            name: "learning state".into(),
            reason,
        };
        let probe: VersionProbe = serde_json::from_str(text)
            .map_err(|e| bad(format!("not a learning-state JSON object: {e}")))?;
        if probe.format.as_deref() != Some(LEARNING_STATE_FORMAT) {
            return Err(bad(format!(
                "`format` is {:?}, expected \"{LEARNING_STATE_FORMAT}\"",
                probe.format
            )));
        }
        match probe.version {
            Some(LEARNING_STATE_VERSION) => {}
            Some(v) => {
                return Err(bad(format!(
                    "version {v} is not supported (this library reads version \
                     {LEARNING_STATE_VERSION})"
                )))
            }
            None => return Err(bad("the `version` key is missing".into())),
        }
        let s: Self = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        let grid = TimeGrid::new(s.h, s.intervals).map_err(|e| bad(e.to_string()))?;
        if s.dof == 0 || s.dof > MAX_STATE_VALUES {
            return Err(bad(format!("dof {} is not a number of joints", s.dof)));
        }
        let expected = grid
            .intervals
            .checked_mul(s.dof)
            .filter(|n| *n <= MAX_STATE_VALUES)
            .ok_or_else(|| {
                bad(format!(
                    "{} × {} input values is too large",
                    s.intervals, s.dof
                ))
            })?;
        if s.u.len() != expected {
            return Err(Error::DimensionMismatch {
                argument: "learning state u",
                expected,
                found: s.u.len(),
            });
        }
        check_finite_input("learning state u", &s.u, s.dof)?;
        s.law.validate(s.dof)?;
        for (l, t) in s.history.iter().enumerate() {
            if !(t.stop_time_s.is_finite() && t.max_error_rad.is_finite()) {
                return Err(bad(format!("history: trial {l} has a non-finite value")));
            }
        }
        Ok(s)
    }
}

/// The first field in which two laws differ, with both values.
fn law_difference(
    saved: &LearningLaw,
    now: &LearningLaw,
) -> Option<(&'static str, String, String)> {
    let d = |field, a: &dyn std::fmt::Debug, b: &dyn std::fmt::Debug| {
        Some((field, format!("{a:?}"), format!("{b:?}")))
    };
    use LearningSignal as S;
    match (&saved.signal, &now.signal) {
        (S::D { gd: a }, S::D { gd: b }) if a != b => return d("gd", a, b),
        (S::Pd { gp: a, .. }, S::Pd { gp: b, .. }) if a != b => return d("gp", a, b),
        (S::Pd { gd: a, .. }, S::Pd { gd: b, .. }) if a != b => return d("gd", a, b),
        (S::Acceleration { ga: a }, S::Acceleration { ga: b }) if a != b => return d("ga", a, b),
        (a, b) if a.name() != b.name() => return d("signal", &a.name(), &b.name()),
        _ => {}
    }
    if saved.weighting != now.weighting {
        return d("weighting", &saved.weighting, &now.weighting);
    }
    if saved.gamma != now.gamma {
        return d("gamma", &saved.gamma, &now.gamma);
    }
    if saved.lead != now.lead {
        return d("lead", &saved.lead, &now.lead);
    }
    if saved.q_filter != now.q_filter {
        return d("q_filter", &saved.q_filter, &now.q_filter);
    }
    if saved.torque_limit != now.torque_limit {
        return d("torque_limit", &saved.torque_limit, &now.torque_limit);
    }
    if saved.after_stop != now.after_stop {
        return d("after_stop", &saved.after_stop, &now.after_stop);
    }
    None
}

/// Refuses a non-finite value of sample-major `u`, naming sample and joint.
fn check_finite_input(name: &str, u: &[f64], dof: usize) -> Result<()> {
    if let Some(i) = u.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidParameter {
            name: name.into(),
            reason: format!(
                "not finite at sample {} joint {}",
                i / dof.max(1),
                i % dof.max(1) + 1
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// D law `Γd = 2`, lead 1, constant weighting, a trial that stopped
    /// after grid row K = 4 with a velocity error of 0.3 rad/s everywhere:
    /// `u* = 0.6` on samples 0 … 3, and past them each tail's closed form.
    #[test]
    fn each_tail_matches_its_closed_form_past_the_stop() {
        const N: usize = 12;
        let grid = TimeGrid::new(0.01, N).unwrap();
        let zero = Signal::zeros(N + 1, 1);
        let reference = Reference::new(grid, zero.clone(), zero.clone(), zero).unwrap();
        let mut rec = TrialRecord::new(grid, 1).unwrap();
        for k in 0..=4 {
            rec.push(
                grid.time(k),
                true,
                &[0.0],
                &[-0.3],
                &[0.0],
                &[0.0],
                &[0.0],
                &[0.0],
            )
            .unwrap();
        }
        rec.finish(grid.time(4) + 0.004, crate::ilc::StopReason::VelocityMin(0))
            .unwrap();
        let ul = Signal::from_fn(N, 1, |k, r| r[0] = k as f64);
        for (tail, want) in [
            (AfterStop::Keep, (|k: usize| k as f64) as fn(usize) -> f64),
            (AfterStop::HoldCorrection, |k| k as f64 + 0.6),
            (AfterStop::HoldInput, |_| 3.6),
        ] {
            let mut law = LearningLaw::new(LearningSignal::D { gd: vec![2.0] });
            law.lead = 1;
            law.after_stop = tail;
            let mut ws = LawWorkspace::new(&law, &reference).unwrap();
            let mut u = ul.clone();
            law.update(&rec, &reference, &Signal::zeros(N, 1), &mut u, &mut ws)
                .unwrap();
            for k in 0..N {
                let w = if k < 4 { k as f64 + 0.6 } else { want(k) };
                assert!(
                    (u.get(k, 0) - w).abs() < 1e-12,
                    "{tail:?} k {k}: {} vs {w}",
                    u.get(k, 0)
                );
            }
        }
    }

    #[test]
    fn butterworth_dc_gain_is_one_and_cutoff_is_half_power() {
        let (fc, h) = (5.0, 1e-3);
        let c = Biquad::butterworth(fc, h);
        let dc = c.b.iter().sum::<f64>() / (1.0 + c.a[0] + c.a[1]);
        assert!((dc - 1.0).abs() < 1e-12);
        // |H(e^{jωh})| at ω = 2π fc is 1/√2 (bilinear with pre-warping).
        let w = 2.0 * std::f64::consts::PI * fc * h;
        let z = |k: f64| (-(k * w)).sin_cos();
        let eval = |coef: [f64; 3]| {
            let (mut re, mut im) = (0.0, 0.0);
            for (k, c) in coef.iter().enumerate() {
                let (s, co) = z(k as f64);
                re += c * co;
                im += c * s;
            }
            (re * re + im * im).sqrt()
        };
        let mag = eval(c.b) / eval([1.0, c.a[0], c.a[1]]);
        assert!(
            (mag - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9,
            "{mag}"
        );
    }

    #[test]
    fn filtering_all_columns_at_once_equals_column_by_column() {
        let c = Biquad::butterworth(7.0, 1e-3);
        let (n, dof, pad) = (300, 3, 143);
        let x: Vec<f64> = (0..n * dof)
            .map(|i| ((i * 7919) % 1000) as f64 * 1e-3 - 0.5 + (i / dof) as f64 * 1e-3)
            .collect();
        let mut rows = x.clone();
        let mut buf = vec![0.0; (n + 2 * pad) * dof];
        let mut state = vec![0.0; 2 * dof];
        c.filtfilt_rows(&mut rows, dof, &mut buf, pad, &mut state);
        for j in 0..dof {
            let mut col: Vec<f64> = (0..n).map(|k| x[k * dof + j]).collect();
            let mut b = vec![0.0; n + 2 * pad];
            c.filtfilt(&mut col, &mut b, pad);
            for k in 0..n {
                assert_eq!(col[k].to_bits(), rows[k * dof + j].to_bits(), "k {k} j {j}");
            }
        }
    }

    #[test]
    fn filtfilt_passes_constants_exactly() {
        let c = Biquad::butterworth(2.0, 1e-2);
        let mut x = vec![0.7; 40];
        let orig = x.clone();
        let mut buf = vec![0.0; 40 + 2 * 50];
        c.filtfilt(&mut x, &mut buf, 50);
        for (a, b) in x.iter().zip(&orig) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }
}
