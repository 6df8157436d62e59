//! A desired trajectory from a CSV file, resampled onto the sample grid.
//!
//! Columns (SI units in the names, as the outputs write them): `t_s`, then
//! `q1_rad … qn_rad`; optionally `qd1_rad_s … qdn_rad_s` and
//! `qdd1_rad_s2 … qddn_rad_s2`. Other columns are an error (a typo must
//! not drop a joint). Times start at 0 and are equally spaced (to 1e-9 of a
//! step); the last time must be a whole number of grid steps `h`.
//!
//! Velocities and accelerations come from the file when given, else by
//! consistent differentiation: the positions are interpolated by a natural
//! cubic spline (second derivative zero at both ends), and `q̇_d`, `q̈_d` are
//! that spline's own derivatives — so `q̇_d` is exactly the derivative of the
//! `q_d` that is tracked, and nothing is differenced twice. With `q̇` given,
//! positions and velocities are interpolated by cubic Hermite segments and
//! `q̈` is the given column (linearly interpolated) or the Hermite
//! segments' second derivative. Where the file's samples fall on the grid
//! they are reproduced exactly.

use sha2::{Digest, Sha256};

use crate::signal::{Reference, Signal, TimeGrid};

use super::build::MAX_INTERVALS;

/// Hex SHA-256 of `bytes` (what `resolved.toml` records of a CSV file).
pub fn sha256_hex(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// Parses a trajectory CSV (`name` for messages) for `dof` joints and
/// samples it on a grid of step `h` (s). Every error says which row or
/// column and what was expected.
pub fn read_trajectory_csv(
    name: &str,
    bytes: &[u8],
    h: f64,
    dof: usize,
) -> Result<Reference, String> {
    if bytes.contains(&0) {
        return Err(format!("`{name}` is a binary file, not a CSV table"));
    }
    let text = std::str::from_utf8(bytes).map_err(|e| {
        format!(
            "`{name}` is not UTF-8 text (byte {}): not a CSV table",
            e.valid_up_to()
        )
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(format!(
            "`{name}` is empty: expected a header `t_s,q1_rad,…`"
        ));
    };
    let cols = Columns::parse(name, header, dof)?;
    let (t, data) = read_rows(name, lines, &cols)?;
    let (step, duration, grid) = time_grid(name, &t, h)?;
    let samples = grid.samples();
    let column = |c: usize| -> Vec<f64> { data.iter().map(|r| r[c]).collect() };
    let (mut q, mut qd, mut qdd) = (
        Signal::zeros(samples, dof),
        Signal::zeros(samples, dof),
        Signal::zeros(samples, dof),
    );
    for j in 0..dof {
        let y = column(cols.q[j]);
        // Positions only: a natural cubic spline; with velocities (and
        // accelerations), Hermite interpolation through them.
        let fit = match &cols.qd {
            None => Fit::Spline(natural_spline_moments(&y, step)),
            Some(qdc) => Fit::Hermite(column(qdc[j]), cols.qdd.as_ref().map(|c| column(c[j]))),
        };
        for k in 0..samples {
            let x = grid.time(k).min(duration);
            let (p, v, a) = match &fit {
                Fit::Spline(m) => spline_eval(&y, m, step, x),
                Fit::Hermite(v, a) => hermite_eval(&y, v, a.as_deref(), step, x),
            };
            q.sample_mut(k)[j] = p;
            qd.sample_mut(k)[j] = v;
            qdd.sample_mut(k)[j] = a;
        }
    }
    Reference::new(grid, q, qd, qdd).map_err(|e| format!("`{name}`: {e}"))
}

/// How one joint's column is interpolated.
enum Fit {
    /// Natural-spline second derivatives at the knots.
    Spline(Vec<f64>),
    /// Velocities and, if given, accelerations at the knots.
    Hermite(Vec<f64>, Option<Vec<f64>>),
}

/// Where each column of the header is.
struct Columns {
    count: usize,
    names: Vec<String>,
    t: usize,
    q: Vec<usize>,
    qd: Option<Vec<usize>>,
    qdd: Option<Vec<usize>>,
}

impl Columns {
    /// `t_s`, `q1_rad … qN_rad`, optionally `qd*_rad_s` and (with them)
    /// `qdd*_rad_s2`; any other column is an error.
    fn parse(name: &str, header: &str, dof: usize) -> Result<Self, String> {
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        let find = |c: &str| cols.iter().position(|x| *x == c);
        let t = find("t_s").ok_or_else(|| {
            format!("`{name}`: the header has no `t_s` column (found `{header}`)")
        })?;
        let col_set =
            |prefix: &str, unit: &str, required: bool| -> Result<Option<Vec<usize>>, String> {
                let idx: Vec<Option<usize>> = (1..=dof)
                    .map(|j| find(&format!("{prefix}{j}_{unit}")))
                    .collect();
                if idx.iter().all(Option::is_none) && !required {
                    return Ok(None);
                }
                match idx.iter().position(Option::is_none) {
                    Some(j) => Err(format!(
                        "`{name}`: missing column `{prefix}{}_{unit}` (the arm has {dof} joints)",
                        j + 1
                    )),
                    None => Ok(Some(idx.into_iter().flatten().collect())),
                }
            };
        let q = col_set("q", "rad", true)?.unwrap_or_default();
        let qd = col_set("qd", "rad_s", false)?;
        let qdd = col_set("qdd", "rad_s2", false)?;
        if qdd.is_some() && qd.is_none() {
            return Err(format!(
                "`{name}`: `qdd*_rad_s2` columns need the `qd*_rad_s` columns too"
            ));
        }
        let known: Vec<usize> = std::iter::once(t)
            .chain(q.iter().copied())
            .chain(qd.iter().flatten().copied())
            .chain(qdd.iter().flatten().copied())
            .collect();
        if let Some(extra) = (0..cols.len()).find(|i| !known.contains(i)) {
            return Err(format!(
                "`{name}`: unexpected column `{}` (expected `t_s`, `q1_rad…q{dof}_rad`, optionally `qd*_rad_s`, `qdd*_rad_s2`)",
                cols[extra]
            ));
        }
        Ok(Self {
            count: cols.len(),
            names: cols.iter().map(|c| c.to_string()).collect(),
            t,
            q,
            qd,
            qdd,
        })
    }
}

/// The data rows: every cell a finite number, as many cells as the
/// header, at most `MAX_INTERVALS + 1` rows. Returns the times and rows.
fn read_rows<'a>(
    name: &str,
    lines: impl Iterator<Item = (usize, &'a str)>,
    cols: &Columns,
) -> Result<(Vec<f64>, Vec<Vec<f64>>), String> {
    let mut t = Vec::new();
    let mut data: Vec<Vec<f64>> = Vec::new();
    for (line_no, line) in lines {
        let row = line_no + 1;
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != cols.count {
            return Err(format!(
                "`{name}` row {row}: {} cells, the header has {}",
                cells.len(),
                cols.count
            ));
        }
        let mut values = Vec::with_capacity(cells.len());
        for (c, cell) in cells.iter().enumerate() {
            let v: f64 = cell.parse().map_err(|_| {
                format!(
                    "`{name}` row {row}, column `{}`: `{cell}` is not a number",
                    cols.names[c]
                )
            })?;
            if !v.is_finite() {
                return Err(format!(
                    "`{name}` row {row}, column `{}`: {v} is not finite",
                    cols.names[c]
                ));
            }
            values.push(v);
        }
        if t.len() > MAX_INTERVALS {
            return Err(format!("`{name}` has more than {} rows", MAX_INTERVALS + 1));
        }
        t.push(values[cols.t]);
        data.push(values);
    }
    Ok((t, data))
}

/// The file's constant time step (starting at 0), its duration and the
/// grid of step `h` over it (a whole number of steps).
fn time_grid(name: &str, t: &[f64], h: f64) -> Result<(f64, f64, TimeGrid), String> {
    if t.len() < 2 {
        return Err(format!(
            "`{name}` has {} data rows; a trajectory needs at least 2",
            t.len()
        ));
    }
    if t[0] != 0.0 {
        return Err(format!(
            "`{name}` row 2: `t_s` must start at 0, got {}",
            t[0]
        ));
    }
    let step = t[1] - t[0];
    if step.is_nan() || step <= 0.0 {
        return Err(format!(
            "`{name}` row 3: `t_s` must increase, got {} after {}",
            t[1], t[0]
        ));
    }
    for (i, w) in t.windows(2).enumerate() {
        if ((w[1] - w[0]) - step).abs() > 1e-9 * step.max(1e-300) + 1e-12 {
            return Err(format!(
                "`{name}` row {}: unequal time steps ({} s here, {step} s at the start); resample the file to a constant step",
                i + 3,
                w[1] - w[0]
            ));
        }
    }
    let duration = *t.last().unwrap_or(&0.0);
    let n = (duration / h).round();
    if !(n >= 1.0
        && n <= MAX_INTERVALS as f64
        && (n * h - duration).abs() <= 1e-9 * duration.max(h))
    {
        return Err(format!(
            "`{name}` lasts {duration} s, which is not a whole number of h = {h} s steps (or is outside 1 … {MAX_INTERVALS} steps)"
        ));
    }
    let grid = TimeGrid::new(h, n as usize).map_err(|e| format!("`{name}`: {e}"))?;
    Ok((step, duration, grid))
}

/// Segment index and local coordinate of `x` on knots `0, dx, 2dx, …`.
fn locate(n: usize, dx: f64, x: f64) -> (usize, f64) {
    let i = ((x / dx).floor() as usize).min(n - 2);
    (i, x - i as f64 * dx)
}

/// Second derivatives `M_i` of the natural cubic spline through `y` on
/// equally spaced knots (Thomas algorithm on `M_{i−1} + 4M_i + M_{i+1} =
/// 6(y_{i+1} − 2y_i + y_{i−1})/dx²`, `M_0 = M_n = 0`).
fn natural_spline_moments(y: &[f64], dx: f64) -> Vec<f64> {
    let n = y.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    let inner = n - 2;
    let mut c = vec![0.0; inner];
    let mut d = vec![0.0; inner];
    for i in 0..inner {
        let rhs = 6.0 * (y[i + 2] - 2.0 * y[i + 1] + y[i]) / (dx * dx);
        let denom = 4.0 - if i > 0 { c[i - 1] } else { 0.0 };
        c[i] = 1.0 / denom;
        d[i] = (rhs - if i > 0 { d[i - 1] } else { 0.0 }) / denom;
    }
    for i in (0..inner).rev() {
        m[i + 1] = d[i] - c[i] * if i + 1 < inner { m[i + 2] } else { 0.0 };
    }
    m
}

/// Value, first and second derivative of the spline at `x`.
fn spline_eval(y: &[f64], m: &[f64], dx: f64, x: f64) -> (f64, f64, f64) {
    let (i, s) = locate(y.len(), dx, x);
    let (a, b) = (dx - s, s);
    let p = m[i] * a * a * a / (6.0 * dx)
        + m[i + 1] * b * b * b / (6.0 * dx)
        + (y[i] / dx - m[i] * dx / 6.0) * a
        + (y[i + 1] / dx - m[i + 1] * dx / 6.0) * b;
    let v = -m[i] * a * a / (2.0 * dx) + m[i + 1] * b * b / (2.0 * dx) + (y[i + 1] - y[i]) / dx
        - (m[i + 1] - m[i]) * dx / 6.0;
    let acc = (m[i] * a + m[i + 1] * b) / dx;
    (p, v, acc)
}

/// Cubic Hermite interpolation of `(y, v)`; the acceleration from `acc`
/// (linear) when given, else the segment's second derivative.
fn hermite_eval(y: &[f64], v: &[f64], acc: Option<&[f64]>, dx: f64, x: f64) -> (f64, f64, f64) {
    let (i, s) = locate(y.len(), dx, x);
    let u = s / dx;
    let (u2, u3) = (u * u, u * u * u);
    let (h00, h10, h01, h11) = (
        2.0 * u3 - 3.0 * u2 + 1.0,
        u3 - 2.0 * u2 + u,
        -2.0 * u3 + 3.0 * u2,
        u3 - u2,
    );
    let p = h00 * y[i] + h10 * dx * v[i] + h01 * y[i + 1] + h11 * dx * v[i + 1];
    let (d00, d10, d01, d11) = (
        6.0 * u2 - 6.0 * u,
        3.0 * u2 - 4.0 * u + 1.0,
        -6.0 * u2 + 6.0 * u,
        3.0 * u2 - 2.0 * u,
    );
    let vel = (d00 * y[i] + d01 * y[i + 1]) / dx + d10 * v[i] + d11 * v[i + 1];
    let a = match acc {
        Some(a) => a[i] + u * (a[i + 1] - a[i]),
        None => {
            let (e00, e10, e01, e11) =
                (12.0 * u - 6.0, 6.0 * u - 4.0, 6.0 - 12.0 * u, 6.0 * u - 2.0);
            (e00 * y[i] + e01 * y[i + 1]) / (dx * dx) + (e10 * v[i] + e11 * v[i + 1]) / dx
        }
    };
    (p, vel, a)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv_of(
        f: impl Fn(f64) -> f64,
        step: f64,
        n: usize,
        with_qd: Option<&dyn Fn(f64) -> f64>,
    ) -> String {
        let mut s = String::from("t_s,q1_rad");
        if with_qd.is_some() {
            s.push_str(",qd1_rad_s");
        }
        s.push('\n');
        for k in 0..=n {
            let t = k as f64 * step;
            s.push_str(&format!("{t},{}", f(t)));
            if let Some(g) = with_qd {
                s.push_str(&format!(",{}", g(t)));
            }
            s.push('\n');
        }
        s
    }

    #[test]
    fn spline_reproduces_a_cubic_with_zero_end_curvature_and_its_samples() {
        // A natural spline reproduces any function whose spline is itself:
        // a straight line exactly; samples on the grid always.
        let text = csv_of(|t| 0.5 + 2.0 * t, 0.01, 100, None);
        let r = read_trajectory_csv("x.csv", text.as_bytes(), 1e-3, 1).unwrap();
        assert_eq!(r.grid().intervals, 1000);
        for k in (0..=1000).step_by(37) {
            let t = k as f64 * 1e-3;
            assert!((r.q().get(k, 0) - (0.5 + 2.0 * t)).abs() < 1e-12);
            assert!((r.qd().get(k, 0) - 2.0).abs() < 1e-9);
            assert!(r.qdd().get(k, 0).abs() < 1e-6);
        }
        // A sine sampled at 10 ms, resampled at 1 ms: the spline's
        // derivatives converge to the true ones (O(Δ²) away from the ends).
        let text = csv_of(|t| (3.0 * t).sin(), 0.01, 200, None);
        let r = read_trajectory_csv("s.csv", text.as_bytes(), 1e-3, 1).unwrap();
        for k in (200..1800).step_by(53) {
            let t = k as f64 * 1e-3;
            assert!((r.q().get(k, 0) - (3.0 * t).sin()).abs() < 1e-5, "q at {t}");
            assert!(
                (r.qd().get(k, 0) - 3.0 * (3.0 * t).cos()).abs() < 1e-3,
                "qd at {t}"
            );
            assert!(
                (r.qdd().get(k, 0) + 9.0 * (3.0 * t).sin()).abs() < 2e-2,
                "qdd at {t}"
            );
        }
        // On-grid samples are kept exactly.
        assert_eq!(r.q().get(100, 0), (3.0f64 * 0.1).sin());
    }

    #[test]
    fn hermite_uses_the_given_velocities() {
        let f = |t: f64| t * t * t;
        let g = |t: f64| 3.0 * t * t;
        let text = csv_of(f, 0.1, 10, Some(&g));
        let r = read_trajectory_csv("h.csv", text.as_bytes(), 1e-2, 1).unwrap();
        // A cubic Hermite reproduces a cubic exactly.
        for k in 0..=100 {
            let t = k as f64 * 1e-2;
            assert!((r.q().get(k, 0) - f(t)).abs() < 1e-12, "{t}");
            assert!((r.qd().get(k, 0) - g(t)).abs() < 1e-10, "{t}");
            assert!((r.qdd().get(k, 0) - 6.0 * t).abs() < 1e-8, "{t}");
        }
    }

    #[test]
    fn broken_files_say_what_is_wrong() {
        let cases: &[(&str, &str)] = &[
            ("", "is empty"),
            ("t_s,q1_rad\n", "at least 2"),
            ("t_s,q2_rad\n0,1\n0.001,1\n", "missing column `q1_rad`"),
            ("t,q1_rad\n0,1\n", "no `t_s` column"),
            ("t_s,q1_rad,x\n0,1,2\n", "unexpected column `x`"),
            (
                "t_s,q1_rad\n0,1\n0.001,abc\n",
                "row 3, column `q1_rad`: `abc` is not a number",
            ),
            ("t_s,q1_rad\n0,1\n0.001,inf\n", "not finite"),
            ("t_s,q1_rad\n0,1\n0.001,1\n0.003,1\n", "unequal time steps"),
            ("t_s,q1_rad\n0.5,1\n0.501,1\n", "must start at 0"),
            ("t_s,q1_rad\n0,1\n0.0015,1\n", "whole number"),
            ("t_s,q1_rad\n0,1\n0.001\n", "1 cells"),
            (
                "t_s,q1_rad,qdd1_rad_s2\n0,1,0\n0.001,1,0\n",
                "need the `qd*_rad_s`",
            ),
        ];
        for (text, want) in cases {
            let e = read_trajectory_csv("f.csv", text.as_bytes(), 1e-3, 1).unwrap_err();
            assert!(e.contains(want), "{text:?}: {e}");
            assert!(e.contains("f.csv"), "{e}");
        }
        let e = read_trajectory_csv("b.csv", &[0x00, 0xff, 0x10], 1e-3, 1).unwrap_err();
        assert!(e.contains("binary"), "{e}");
        let e = read_trajectory_csv("u.csv", &[b't', 0xff, 0xfe], 1e-3, 1).unwrap_err();
        assert!(e.contains("UTF-8"), "{e}");
    }

    #[test]
    fn sha256_of_abc() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
