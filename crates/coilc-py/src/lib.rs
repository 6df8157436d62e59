//! Python bindings of coilc (the extension module `coilc._coilc`).
//!
//! Arrays: every numeric argument is a NumPy `float64` array (or a list,
//! converted). Another dtype is refused with a `ValueError` naming the
//! argument — a silent cast could hide an integer array of joint indices
//! passed by mistake. A non-contiguous `float64` array (a slice with a
//! step, a transposed view) is copied once into a contiguous buffer; a
//! contiguous one is read in place. `out=` arrays must be contiguous,
//! writable `float64` of the exact result shape (they are written in place,
//! so a copy would defeat them). Non-finite inputs are a `ValueError` naming
//! the argument, the sample and the joint (1-based).
//!
//! The GIL is released for every batch loop and for experiment runs.

use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use coilc::experiment::{self, Experiment as Exp, Outcome, Plan, RunOptions, Source};
use coilc::ilc::{
    LawWorkspace, LearningLaw, LearningState as LState, Method, StopMonitor, StopReason,
    TrialRecord, Verdict,
};
use coilc::{Data, Model as CModel, Reference, Signal, TimeGrid};
use numpy::{
    PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

create_exception!(
    _coilc,
    ExperimentError,
    PyException,
    "An experiment file (or dict) has problems; str(e) holds every one, one per line, as `coilc check` prints them."
);
create_exception!(
    _coilc,
    CoilcError,
    PyRuntimeError,
    "The library reported an error while computing (a diverging simulation, a cancelled run)."
);

fn value_err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn lib_err(e: coilc::Error) -> PyErr {
    match e {
        coilc::Error::DimensionMismatch { .. }
        | coilc::Error::InvalidModel { .. }
        | coilc::Error::NonFinite { .. } => value_err(e),
        other => CoilcError::new_err(other.to_string()),
    }
}

// ---------------------------------------------------------------- arrays

/// A float64 input array, borrowed read-only (lists are converted).
fn arg<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let arr: Bound<'py, PyArrayDyn<f64>> = match obj.cast::<PyArrayDyn<f64>>() {
        Ok(a) => a.clone(),
        Err(_) => {
            if let Ok(u) = obj.cast::<numpy::PyUntypedArray>() {
                return Err(PyValueError::new_err(format!(
                    "{name}: expected a float64 array, got dtype {}",
                    u.dtype()
                )));
            }
            // A list or tuple: converted by NumPy, then checked as an array.
            let np = obj.py().import("numpy")?;
            let conv = np.call_method1("asarray", (obj, "float64")).map_err(|e| {
                PyValueError::new_err(format!(
                    "{name}: expected a float64 array or a list of numbers ({e})"
                ))
            })?;
            conv.cast::<PyArrayDyn<f64>>()
                .map_err(|_| PyValueError::new_err(format!("{name}: not convertible to float64")))?
                .clone()
        }
    };
    arr.try_readonly()
        .map_err(|e| PyValueError::new_err(format!("{name}: {e}")))
}

/// The array's elements in C order: borrowed when contiguous, else copied.
fn view<'a>(a: &'a PyReadonlyArrayDyn<'_, f64>) -> Cow<'a, [f64]> {
    match a.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(a.as_array().iter().copied().collect()),
    }
}

/// `None` for one state `(dof,)`, `Some(n)` for a batch `(n, dof)`.
fn batch_of(name: &str, shape: &[usize], dof: usize) -> PyResult<Option<usize>> {
    match shape {
        [d] if *d == dof => Ok(None),
        [n, d] if *d == dof => Ok(Some(*n)),
        _ => Err(PyValueError::new_err(format!(
            "{name}: expected shape ({dof},) or (n, {dof}), got {shape:?}"
        ))),
    }
}

fn check_finite(name: &str, data: &[f64], dof: usize, batched: bool) -> PyResult<()> {
    if let Some(i) = data.iter().position(|x| !x.is_finite()) {
        let (row, j) = (i / dof, i % dof + 1);
        let at = if batched {
            format!("row {row}, joint {j}")
        } else {
            format!("joint {j}")
        };
        return Err(PyValueError::new_err(format!(
            "{name}: {at} is {} (every value must be finite)",
            data[i]
        )));
    }
    Ok(())
}

type Kernel = dyn Fn(&CModel, &mut Data, &[&[f64]], &mut [f64]) -> coilc::Result<()> + Send + Sync;

/// Checks the inputs, prepares the output (new or `out=`) and runs `f` once
/// per state; a batch runs with the GIL released.
fn eval<'py>(
    py: Python<'py>,
    model: &CModel,
    data: &mut Data,
    inputs: &[(&str, &Bound<'py, PyAny>)],
    out_tail: &[usize],
    out: Option<&Bound<'py, PyAny>>,
    f: &Kernel,
) -> PyResult<Bound<'py, PyAny>> {
    let dof = model.dof();
    let mut guards = Vec::with_capacity(inputs.len());
    let mut batch: Option<Option<usize>> = None;
    for (name, obj) in inputs {
        let g = arg(obj, name)?;
        let b = batch_of(name, g.shape(), dof)?;
        match batch {
            None => batch = Some(b),
            Some(prev) if prev != b => {
                return Err(PyValueError::new_err(format!(
                    "{name}: shape {:?} does not match `{}` (shape {:?})",
                    g.shape(),
                    inputs[0].0,
                    guards
                        .first()
                        .map(|g: &PyReadonlyArrayDyn<f64>| g.shape().to_vec())
                        .unwrap_or_default()
                )))
            }
            _ => {}
        }
        guards.push(g);
    }
    let batch = batch.flatten();
    let views: Vec<Cow<[f64]>> = guards.iter().map(view).collect();
    for ((name, _), v) in inputs.iter().zip(&views) {
        check_finite(name, v, dof, batch.is_some())?;
    }
    let mut shape: Vec<usize> = batch.into_iter().collect();
    shape.extend_from_slice(out_tail);
    let result: Bound<'py, PyArrayDyn<f64>> = match out {
        Some(o) => {
            let a = o.cast::<PyArrayDyn<f64>>().map_err(|_| {
                PyValueError::new_err("out: expected a float64 numpy array".to_string())
            })?;
            if a.shape() != shape.as_slice() {
                return Err(PyValueError::new_err(format!(
                    "out: expected shape {shape:?}, got {:?}",
                    a.shape()
                )));
            }
            a.clone()
        }
        None => PyArrayDyn::<f64>::zeros(py, shape.clone(), false),
    };
    {
        let mut rw = result
            .try_readwrite()
            .map_err(|e| PyValueError::new_err(format!("out: {e}")))?;
        let dst = rw.as_slice_mut().map_err(|_| {
            PyValueError::new_err("out: must be C-contiguous (it is written in place)")
        })?;
        let stride: usize = out_tail.iter().product();
        let n = batch.unwrap_or(1);
        let slices: Vec<&[f64]> = views.iter().map(|v| &v[..]).collect();
        let run = |data: &mut Data, dst: &mut [f64]| -> coilc::Result<()> {
            let mut row: Vec<&[f64]> = slices.clone();
            for k in 0..n {
                for (r, s) in row.iter_mut().zip(&slices) {
                    *r = &s[k * dof..(k + 1) * dof];
                }
                f(model, data, &row, &mut dst[k * stride..(k + 1) * stride])?;
            }
            Ok(())
        };
        if batch.is_some() {
            py.detach(|| run(data, dst)).map_err(lib_err)?;
        } else {
            run(data, dst).map_err(lib_err)?;
        }
    }
    Ok(result.into_any())
}

fn copy_matrix(m: &impl std::ops::Index<(usize, usize), Output = f64>, n: usize, dst: &mut [f64]) {
    for r in 0..n {
        for c in 0..n {
            dst[r * n + c] = m[(r, c)];
        }
    }
}

// ---------------------------------------------------------------- Model

/// A rigid-body arm model and its workspace.
#[pyclass(module = "coilc._coilc", name = "Model")]
struct Model {
    model: CModel,
    data: Data,
}

impl Model {
    fn wrap(model: CModel) -> Self {
        let data = Data::new(&model);
        Self { model, data }
    }
}

#[pymethods]
impl Model {
    /// A built-in arm by name (`"puma560"`, `"puma560_akb"`, ...).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        coilc::models::by_name(name).map(Self::wrap).ok_or_else(|| {
            PyValueError::new_err(format!(
                "name: no built-in arm `{name}` (built-ins: {})",
                coilc::models::NAMES.join(", ")
            ))
        })
    }

    /// An arm from a URDF file: the chain from the root to `tip` (chosen
    /// automatically when `None`); `rigid=True` ignores joint friction.
    #[staticmethod]
    #[pyo3(signature = (path, tip=None, rigid=false))]
    fn from_urdf(path: PathBuf, tip: Option<String>, rigid: bool) -> PyResult<Self> {
        let opts = coilc::urdf::UrdfOptions { tip, rigid };
        coilc::urdf::load_file(&path, &opts)
            .map(Self::wrap)
            .map_err(value_err)
    }

    /// An arm from a dict in the experiment file's `[arm.table]` format.
    #[staticmethod]
    fn from_table(py: Python<'_>, table: &Bound<'_, PyAny>) -> PyResult<Self> {
        let json = py
            .import("json")?
            .call_method1("dumps", (table,))?
            .extract::<String>()?;
        let t: coilc::arm::ArmTable =
            serde_json::from_str(&json).map_err(|e| value_err(format!("table: {e}")))?;
        t.to_model().map(Self::wrap).map_err(value_err)
    }

    /// The arm's name.
    #[getter]
    fn name(&self) -> String {
        self.model.name().to_string()
    }

    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn __repr__(&self) -> String {
        format!("Model({:?}, dof={})", self.model.name(), self.model.dof())
    }

    /// Inverse dynamics τ = M(q)q̈ + C(q,q̇)q̇ + g(q) + τ_f(q̇), N·m.
    #[pyo3(signature = (q, qd, qdd, out=None))]
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let dof = self.model.dof();
        eval(
            py,
            &self.model,
            &mut self.data,
            &[("q", q), ("qd", qd), ("qdd", qdd)],
            &[dof],
            out,
            &|m, d, a, o| {
                o.copy_from_slice(coilc::rnea(m, d, a[0], a[1], a[2])?);
                Ok(())
            },
        )
    }

    /// Forward dynamics q̈ = M(q)⁻¹(τ − C(q,q̇)q̇ − g(q) − τ_f(q̇)), rad/s².
    #[pyo3(signature = (q, qd, tau, out=None))]
    fn aba<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let dof = self.model.dof();
        eval(
            py,
            &self.model,
            &mut self.data,
            &[("q", q), ("qd", qd), ("tau", tau)],
            &[dof],
            out,
            &|m, d, a, o| {
                o.copy_from_slice(coilc::aba(m, d, a[0], a[1], a[2])?);
                Ok(())
            },
        )
    }

    /// Joint-space mass matrix M(q) (with armature), shape (dof, dof).
    #[pyo3(signature = (q, out=None))]
    fn crba<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let dof = self.model.dof();
        eval(
            py,
            &self.model,
            &mut self.data,
            &[("q", q)],
            &[dof, dof],
            out,
            &move |m, d, a, o| {
                copy_matrix(coilc::crba(m, d, a[0])?, dof, o);
                Ok(())
            },
        )
    }

    /// Gravity torque g(q), N·m.
    #[pyo3(signature = (q, out=None))]
    fn gravity<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let dof = self.model.dof();
        eval(
            py,
            &self.model,
            &mut self.data,
            &[("q", q)],
            &[dof],
            out,
            &|m, d, a, o| {
                o.copy_from_slice(coilc::gravity(m, d, a[0])?);
                Ok(())
            },
        )
    }

    /// Coriolis and centrifugal torque C(q,q̇)q̇ (no friction), N·m.
    #[pyo3(signature = (q, qd, out=None))]
    fn coriolis<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let dof = self.model.dof();
        eval(
            py,
            &self.model,
            &mut self.data,
            &[("q", q), ("qd", qd)],
            &[dof],
            out,
            &|m, d, a, o| {
                o.copy_from_slice(coilc::coriolis(m, d, a[0], a[1])?);
                Ok(())
            },
        )
    }

    /// Tool pose world ← tool as a 4×4 homogeneous matrix (m), shape (4, 4).
    #[pyo3(signature = (q, out=None))]
    fn forward_kinematics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        eval(
            py,
            &self.model,
            &mut self.data,
            &[("q", q)],
            &[4, 4],
            out,
            &|m, d, a, o| {
                copy_matrix(coilc::forward_kinematics(m, d, a[0])?, 4, o);
                Ok(())
            },
        )
    }
}

// ---------------------------------------------------------------- module

#[pymodule]
fn _coilc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ExperimentError", m.py().get_type::<ExperimentError>())?;
    m.add("CoilcError", m.py().get_type::<CoilcError>())?;
    m.add_class::<Model>()?;
    Ok(())
}
