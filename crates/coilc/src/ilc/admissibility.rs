//! Admissible desired trajectories (paper eqs. 11 and 13; docs/discrete-time.md).
//!
//! - BEA (hyper-tube, eq. 11): `y_d` stays at least `ε` inside every
//!   position bound, so the whole `ε`-tube lies in the box.
//! - COILC (eq. 13): `y_d` stays strictly more than `μ` inside every bound.
//!
//! A trajectory that breaks the rule is refused before any trial runs with
//! [`Error::InadmissibleTrajectory`] naming the worst output and time.

use crate::error::{Error, Result};
use crate::ilc::stop::{ConstraintBox, Method};
use crate::signal::{Reference, Signal};

/// The worst (smallest) signed distance of a desired signal to its bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorstMargin {
    /// 0-based output (joint) index.
    pub output: usize,
    /// Grid sample index.
    pub sample: usize,
    /// Time of that sample, s.
    pub time: f64,
    /// `min(x − lo, hi − x)` there (rad or rad/s; negative outside).
    pub margin: f64,
}

fn check_dof(reference: &Reference, bounds: &ConstraintBox) -> Result<()> {
    bounds.validate()?;
    if bounds.dof() != reference.dof() {
        return Err(Error::DimensionMismatch {
            argument: "constraint box",
            expected: reference.dof(),
            found: bounds.dof(),
        });
    }
    Ok(())
}

fn worst(reference: &Reference, x: &Signal, lo: &[f64], hi: &[f64]) -> WorstMargin {
    let mut w = WorstMargin {
        output: 0,
        sample: 0,
        time: 0.0,
        margin: f64::INFINITY,
    };
    for k in 0..x.samples() {
        for (j, v) in x.sample(k).iter().enumerate() {
            let m = (v - lo[j]).min(hi[j] - v);
            if m < w.margin {
                w = WorstMargin {
                    output: j,
                    sample: k,
                    time: reference.grid().time(k),
                    margin: m,
                };
            }
        }
    }
    w
}

/// The smallest distance of `y_d = reference.q` to its position bounds over
/// all samples and outputs, `min_{k,j} min(y_d,j[k] − Y_j^min, Y_j^max −
/// y_d,j[k])` (rad), and where it occurs. The box must have the
/// reference's `dof`.
pub fn position_margin(reference: &Reference, bounds: &ConstraintBox) -> Result<WorstMargin> {
    check_dof(reference, bounds)?;
    Ok(worst(
        reference,
        reference.q(),
        bounds.q_min(),
        bounds.q_max(),
    ))
}

/// The smallest distance of `q̇_d = reference.qd` to the box's velocity
/// bounds (rad/s), or `None` when the box has none.
pub fn velocity_margin(
    reference: &Reference,
    bounds: &ConstraintBox,
) -> Result<Option<WorstMargin>> {
    check_dof(reference, bounds)?;
    Ok(match (&bounds.qd_min(), &bounds.qd_max()) {
        (Some(lo), Some(hi)) => Some(worst(reference, reference.qd(), lo, hi)),
        _ => None,
    })
}

/// BEA's hyper-tube rule (eq. 11): `position_margin ≥ eps` (rad). Returns
/// the worst margin when admissible.
pub fn check_bea(reference: &Reference, bounds: &ConstraintBox, eps: f64) -> Result<WorstMargin> {
    if !(eps.is_finite() && eps > 0.0) {
        return Err(Error::InvalidParameter {
            name: "eps".into(),
            reason: format!("the error bound must be positive and finite, got {eps}"),
        });
    }
    let w = position_margin(reference, bounds)?;
    if w.margin < eps {
        return Err(refusal("bea", w, eps));
    }
    Ok(w)
}

/// COILC's rule (eq. 13): `position_margin > mu` (rad, strictly). Returns
/// the worst margin when admissible.
pub fn check_coilc(reference: &Reference, bounds: &ConstraintBox, mu: f64) -> Result<WorstMargin> {
    if !(mu.is_finite() && mu >= 0.0) {
        return Err(Error::InvalidParameter {
            name: "mu".into(),
            reason: format!("the accuracy must be ≥ 0 and finite, got {mu}"),
        });
    }
    let w = position_margin(reference, bounds)?;
    if w.margin <= mu {
        return Err(refusal("coilc", w, mu));
    }
    Ok(w)
}

/// The rule of `method`: BEA needs `eps` (rad), COILC `mu` (rad); standard
/// ILC has none and only checks the shapes.
pub fn check_admissible(
    method: Method,
    reference: &Reference,
    bounds: &ConstraintBox,
    eps: f64,
    mu: f64,
) -> Result<WorstMargin> {
    match method {
        Method::Standard => position_margin(reference, bounds),
        Method::Bea => check_bea(reference, bounds, eps),
        Method::Coilc | Method::CoilcBraking => check_coilc(reference, bounds, mu),
    }
}

/// The desired velocity stays at least `required` (rad/s, ≥ 0) inside the
/// box's velocity bounds. Refuses with [`Error::InadmissibleTrajectory`]
/// (`method: "velocity bounds"`, the margin in rad/s). Returns the worst
/// margin, or `None` when the box has no velocity bounds.
pub fn check_velocity(
    reference: &Reference,
    bounds: &ConstraintBox,
    required: f64,
) -> Result<Option<WorstMargin>> {
    if !(required.is_finite() && required >= 0.0) {
        return Err(Error::InvalidParameter {
            name: "required".into(),
            reason: format!("the velocity margin must be ≥ 0 and finite, got {required}"),
        });
    }
    let w = velocity_margin(reference, bounds)?;
    if let Some(w) = w {
        if w.margin < required {
            return Err(refusal("velocity bounds", w, required));
        }
    }
    Ok(w)
}

fn refusal(method: &'static str, w: WorstMargin, required: f64) -> Error {
    Error::InadmissibleTrajectory {
        method,
        output: w.output,
        time: w.time,
        margin: w.margin,
        required,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::TimeGrid;

    /// Joint 1 constant 0; joint 2 = 1.8 + 0.5·sin(πt) on [0, 1] s, closest
    /// to its upper bound 2.4 at t = 0.5 s (margin 0.1).
    fn setup() -> (Reference, ConstraintBox) {
        let grid = TimeGrid::new(0.01, 100).unwrap();
        let pi = std::f64::consts::PI;
        let q = Signal::from_fn(101, 2, |k, r| {
            let t = grid.time(k);
            r[0] = 0.0;
            r[1] = 1.8 + 0.5 * (pi * t).sin();
        });
        let qd = Signal::from_fn(101, 2, |k, r| {
            r[0] = 0.0;
            r[1] = 0.5 * pi * (pi * grid.time(k)).cos();
        });
        let reference = Reference::new(grid, q, qd, Signal::zeros(101, 2)).unwrap();
        let b = ConstraintBox::new(
            vec![-1.0, 1.0],
            vec![1.0, 2.4],
            Some(vec![-1.0, -1.0]),
            Some(vec![1.0, 1.0]),
        )
        .unwrap();
        (reference, b)
    }

    #[test]
    fn margin_finds_the_worst_output_and_time() {
        let (r, b) = setup();
        let w = position_margin(&r, &b).unwrap();
        assert_eq!((w.output, w.sample), (1, 50));
        assert!((w.margin - 0.1).abs() < 1e-12);
    }

    #[test]
    fn bea_and_coilc_refuse_naming_output_and_time() {
        let (r, b) = setup();
        assert!(
            check_bea(&r, &b, 0.1 - 1e-9).is_ok(),
            "at least eps inside is enough"
        );
        match check_bea(&r, &b, 0.15).unwrap_err() {
            Error::InadmissibleTrajectory {
                method,
                output,
                time,
                margin,
                required,
            } => {
                assert_eq!((method, output), ("bea", 1));
                assert!((time - 0.5).abs() < 1e-12);
                assert!((margin - 0.1).abs() < 1e-12 && required == 0.15);
            }
            e => panic!("{e}"),
        }
        assert!(check_coilc(&r, &b, 0.09).is_ok());
        let e = check_coilc(&r, &b, 0.1 + 1e-9).unwrap_err();
        assert!(e.to_string().contains("joint 2 at t = 0.5000"), "{e}");
        assert!(check_admissible(Method::Standard, &r, &b, 9.0, 9.0).is_ok());
    }

    #[test]
    fn velocity_check_reports_the_margin() {
        let (r, b) = setup();
        // max |q̇_d,2| = π/2 > 1 at t = 0: outside the velocity box.
        let e = check_velocity(&r, &b, 0.0).unwrap_err();
        match e {
            Error::InadmissibleTrajectory {
                output,
                time,
                margin,
                ..
            } => {
                assert_eq!(output, 1);
                assert!(time == 0.0 || (time - 1.0).abs() < 1e-12);
                assert!((margin - (1.0 - 0.5 * std::f64::consts::PI)).abs() < 1e-9);
            }
            e => panic!("{e}"),
        }
        let slow = ConstraintBox::new(
            b.q_min().to_vec(),
            b.q_max().to_vec(),
            Some(vec![-2.0; 2]),
            Some(vec![2.0; 2]),
        )
        .unwrap();
        let w = check_velocity(&r, &slow, 0.1).unwrap().unwrap();
        assert!((w.margin - (2.0 - 0.5 * std::f64::consts::PI)).abs() < 1e-9);
        let none = ConstraintBox::positions(b.q_min().to_vec(), b.q_max().to_vec()).unwrap();
        assert_eq!(check_velocity(&r, &none, 0.1).unwrap(), None);
    }
}
