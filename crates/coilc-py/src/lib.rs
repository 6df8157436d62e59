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
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Duration;

use coilc::experiment::{self, Experiment as Exp, Outcome, Plan, RunOptions, Source};
use coilc::ilc::Verdict;
use coilc::robot::{ErrorKind, Session as RobotSession, SessionError};
use coilc::{Data, Model as CModel, Signal, TimeGrid};
use coilc_report::outdir::Staging;
use coilc_report::{results, sweep_dir};
use numpy::{
    PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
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
    // `as_slice` also accepts Fortran order (a transposed view), whose
    // memory order is not the row order read here: only C order is borrowed.
    match a.as_slice() {
        Ok(s) if a.is_c_contiguous() => Cow::Borrowed(s),
        _ => Cow::Owned(a.as_array().iter().copied().collect()),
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

/// Most values one batch call reads or writes per array (2 GiB of f64).
const MAX_BATCH_VALUES: usize = 1 << 28;

/// A state (q, q̇, …) → result computation on one model.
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
    // Sizes are checked before anything is copied or allocated: a
    // zero-stride view of 10⁹ rows is a few bytes to NumPy but would be
    // gigabytes here.
    let rows = batch.unwrap_or(1);
    let out_values = rows.checked_mul(out_tail.iter().product::<usize>().max(dof));
    match out_values {
        Some(v) if v <= MAX_BATCH_VALUES => {}
        _ => {
            return Err(pyo3::exceptions::PyMemoryError::new_err(format!(
                "{}: a batch of {rows} states is more than the {MAX_BATCH_VALUES} values \
                 allowed per call; split it",
                inputs[0].0
            )))
        }
    }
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
        let c_order = rw.is_c_contiguous();
        let dst = match rw.as_slice_mut() {
            Ok(d) if c_order => d,
            _ => {
                return Err(PyValueError::new_err(
                    "out: must be C-contiguous (it is written in place)",
                ))
            }
        };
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

/// A rigid-body arm model: immutable (`frozen`), so one `Model` may be
/// used from many threads at once. Each dynamics call uses its own
/// workspace — a fresh one per call, or the `data=` workspace from
/// `model.data()` (Pinocchio's Model/Data split), reused without
/// allocating.
#[pyclass(module = "coilc._coilc", name = "Model", frozen)]
struct Model {
    model: CModel,
    id: u64,
}

/// A workspace of one `Model` (`model.data()`): pass it as `data=` to the
/// dynamics calls to reuse it. One thread at a time per `Data`.
#[pyclass(module = "coilc._coilc", name = "Data")]
struct PyData {
    data: Data,
    model_id: u64,
}

static MODEL_IDS: AtomicU64 = AtomicU64::new(1);

impl Model {
    fn wrap(model: CModel) -> Self {
        Self {
            model,
            id: MODEL_IDS.fetch_add(1, Ordering::Relaxed),
        }
    }

    /// Runs `f` with the given workspace (checked to be this model's) or a
    /// fresh one.
    fn with_data<R>(
        &self,
        data: Option<&Bound<'_, PyData>>,
        f: impl FnOnce(&mut Data) -> PyResult<R>,
    ) -> PyResult<R> {
        match data {
            None => f(&mut Data::new(&self.model)),
            Some(d) => {
                let mut d = d.try_borrow_mut().map_err(|_| {
                    PyRuntimeError::new_err(
                        "data: this Data is in use by another call (one thread at a time per \
                         Data; make one per thread with model.data())",
                    )
                })?;
                if d.model_id != self.id {
                    return Err(value_err(
                        "data: this Data belongs to another Model (make it with model.data())",
                    ));
                }
                f(&mut d.data)
            }
        }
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

    /// The same arm with joint friction on or off.
    fn with_friction(&self, on: bool) -> Self {
        Self::wrap(self.model.with_friction(on))
    }

    /// The same arm with motor armature (G²·Jm in M) on or off.
    fn with_armature(&self, on: bool) -> Self {
        Self::wrap(self.model.with_armature(on))
    }

    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.model.dof()
    }

    /// A workspace for this model, to pass as `data=` (one per thread).
    fn data(&self) -> PyData {
        PyData {
            data: Data::new(&self.model),
            model_id: self.id,
        }
    }

    fn __repr__(&self) -> String {
        format!("Model({:?}, dof={})", self.model.name(), self.model.dof())
    }

    /// Inverse dynamics τ = M(q)q̈ + C(q,q̇)q̇ + g(q) + τ_f(q̇), N·m.
    ///
    /// `q` (rad), `qd` (rad/s), `qdd` (rad/s²): shape (dof,) or (n, dof);
    /// returns τ of the same shape (into `out` when given).
    #[pyo3(signature = (q, qd, qdd, out=None, data=None))]
    fn rnea<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        data: Option<&Bound<'py, PyData>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let dof = self.model.dof();
        self.with_data(data, |d| {
            eval(
                py,
                &self.model,
                d,
                &[("q", q), ("qd", qd), ("qdd", qdd)],
                &[dof],
                out,
                &|m, d, a, o| {
                    o.copy_from_slice(coilc::rnea(m, d, a[0], a[1], a[2])?);
                    Ok(())
                },
            )
        })
    }

    /// Forward dynamics q̈ = M(q)⁻¹(τ − C(q,q̇)q̇ − g(q) − τ_f(q̇)), rad/s².
    ///
    /// `q` (rad), `qd` (rad/s), `tau` (N·m): shape (dof,) or (n, dof);
    /// returns q̈ of the same shape.
    #[pyo3(signature = (q, qd, tau, out=None, data=None))]
    fn aba<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        data: Option<&Bound<'py, PyData>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let dof = self.model.dof();
        self.with_data(data, |d| {
            eval(
                py,
                &self.model,
                d,
                &[("q", q), ("qd", qd), ("tau", tau)],
                &[dof],
                out,
                &|m, d, a, o| {
                    o.copy_from_slice(coilc::aba(m, d, a[0], a[1], a[2])?);
                    Ok(())
                },
            )
        })
    }

    /// Joint-space mass matrix M(q) (with armature), kg·m².
    ///
    /// `q` (rad): (dof,) → (dof, dof), or (n, dof) → (n, dof, dof).
    #[pyo3(signature = (q, out=None, data=None))]
    fn crba<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        data: Option<&Bound<'py, PyData>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let dof = self.model.dof();
        self.with_data(data, |d| {
            eval(
                py,
                &self.model,
                d,
                &[("q", q)],
                &[dof, dof],
                out,
                &move |m, d, a, o| {
                    copy_matrix(coilc::crba(m, d, a[0])?, dof, o);
                    Ok(())
                },
            )
        })
    }

    /// Gravity torque g(q) (the torque that holds the arm still), N·m.
    ///
    /// `q` (rad): (dof,) or (n, dof); returns the same shape.
    #[pyo3(signature = (q, out=None, data=None))]
    fn gravity<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        data: Option<&Bound<'py, PyData>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let dof = self.model.dof();
        self.with_data(data, |d| {
            eval(
                py,
                &self.model,
                d,
                &[("q", q)],
                &[dof],
                out,
                &|m, d, a, o| {
                    o.copy_from_slice(coilc::gravity(m, d, a[0])?);
                    Ok(())
                },
            )
        })
    }

    /// Coriolis and centrifugal torque C(q,q̇)q̇ (no friction), N·m.
    ///
    /// `q` (rad), `qd` (rad/s): (dof,) or (n, dof); returns the same shape.
    #[pyo3(signature = (q, qd, out=None, data=None))]
    fn coriolis<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        data: Option<&Bound<'py, PyData>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let dof = self.model.dof();
        self.with_data(data, |d| {
            eval(
                py,
                &self.model,
                d,
                &[("q", q), ("qd", qd)],
                &[dof],
                out,
                &|m, d, a, o| {
                    o.copy_from_slice(coilc::coriolis(m, d, a[0], a[1])?);
                    Ok(())
                },
            )
        })
    }

    /// Tool pose world ← tool as a 4×4 homogeneous matrix (translation in m).
    ///
    /// `q` (rad): (dof,) → (4, 4), or (n, dof) → (n, 4, 4).
    #[pyo3(signature = (q, out=None, data=None))]
    fn forward_kinematics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
        data: Option<&Bound<'py, PyData>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.with_data(data, |d| {
            eval(
                py,
                &self.model,
                d,
                &[("q", q)],
                &[4, 4],
                out,
                &|m, d, a, o| {
                    copy_matrix(coilc::forward_kinematics(m, d, a[0])?, 4, o);
                    Ok(())
                },
            )
        })
    }

    /// The arm as a MuJoCo model (MJCF text; `mujoco.MjModel.from_xml_string`
    /// loads it): joint frames, masses, full inertias, armature, damping and
    /// dry friction from the motor data, `<motor>` actuators, gravity;
    /// `timestep` in s. `integrator`: `"euler"`, `"implicitfast"`,
    /// `"implicit"` or `"rk4"`. `joint_ranges`: position limits as joint
    /// ranges; `torque_limits`: as `ctrlrange`; `dry_friction`: write
    /// `frictionloss`; `visual`: capsules to look at (no mass, no contacts).
    #[pyo3(signature = (timestep=0.001, integrator="euler", joint_ranges=true, torque_limits=true, dry_friction=true, visual=true))]
    fn to_mjcf(
        &self,
        timestep: f64,
        integrator: &str,
        joint_ranges: bool,
        torque_limits: bool,
        dry_friction: bool,
        visual: bool,
    ) -> PyResult<String> {
        let opts = mjcf_options(
            timestep,
            integrator,
            joint_ranges,
            torque_limits,
            dry_friction,
            visual,
        )?;
        coilc::mjcf::to_mjcf(&self.model, &opts).map_err(lib_value_err)
    }
}

/// `coilc::mjcf::MjcfOptions` from the Python keywords.
fn mjcf_options(
    timestep: f64,
    integrator: &str,
    joint_ranges: bool,
    torque_limits: bool,
    dry_friction: bool,
    visual: bool,
) -> PyResult<coilc::mjcf::MjcfOptions> {
    use coilc::mjcf::MjcfIntegrator as I;
    let integrator = match integrator.to_ascii_lowercase().as_str() {
        "euler" => I::Euler,
        "implicitfast" => I::ImplicitFast,
        "implicit" => I::Implicit,
        "rk4" => I::Rk4,
        other => {
            return Err(value_err(format!(
                "integrator: `{other}` is not one of euler, implicitfast, implicit, rk4"
            )))
        }
    };
    Ok(coilc::mjcf::MjcfOptions {
        timestep,
        integrator,
        joint_ranges,
        torque_limits,
        dry_friction,
        payload: None,
        visual,
    })
}

fn lib_value_err(e: coilc::Error) -> PyErr {
    value_err(e)
}

// ---------------------------------------------------------------- Experiment

fn problems(p: experiment::Problems) -> PyErr {
    ExperimentError::new_err(p.to_string())
}

fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(value_err)?;
    py.import("json")?.call_method1("loads", (text,))
}

/// An experiment (the TOML file's content) and the folder its relative
/// paths (a CSV trajectory, a URDF) start from.
#[pyclass(module = "coilc._coilc", name = "Experiment")]
struct Experiment {
    exp: Exp,
    src: Source,
    base: PathBuf,
    // `set=` of `from_toml`: a sweep re-parses the text with them.
    overrides: Vec<String>,
}

impl Experiment {
    fn plan(&self) -> PyResult<Plan> {
        experiment::build(&self.exp, &self.src, &self.base).map_err(problems)
    }
}

#[pymethods]
impl Experiment {
    /// Reads an experiment file; `set` holds `key.path=value` overrides (as
    /// `coilc run --set`).
    #[staticmethod]
    #[pyo3(signature = (path, set=None))]
    fn from_toml(path: PathBuf, set: Option<Vec<String>>) -> PyResult<Self> {
        let set = set.unwrap_or_default();
        let (exp, src) = experiment::load_file(&path, &set).map_err(problems)?;
        let base = path
            .parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        Ok(Self {
            exp,
            src,
            base,
            overrides: set,
        })
    }

    /// An experiment from TOML text; relative paths start at `base_dir`
    /// (default: the current folder).
    #[staticmethod]
    #[pyo3(signature = (text, base_dir=None, set=None))]
    fn from_toml_str(
        text: &str,
        base_dir: Option<PathBuf>,
        set: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let set = set.unwrap_or_default();
        let (exp, src) = experiment::parse("<string>", text, &set).map_err(problems)?;
        Ok(Self {
            overrides: set,
            exp,
            src,
            base: base_dir.unwrap_or_else(|| PathBuf::from(".")),
        })
    }

    /// An experiment from a dict with the file's structure (as `to_dict`
    /// returns); checked exactly as a file is.
    #[staticmethod]
    #[pyo3(signature = (d, base_dir=None))]
    fn from_dict(
        py: Python<'_>,
        d: &Bound<'_, PyAny>,
        base_dir: Option<PathBuf>,
    ) -> PyResult<Self> {
        let json: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
        let v: serde_json::Value = serde_json::from_str(&json).map_err(value_err)?;
        let text =
            toml::to_string(&v).map_err(|e| value_err(format!("d: not a TOML document: {e}")))?;
        let (exp, src) = experiment::parse("<dict>", &text, &[]).map_err(problems)?;
        Ok(Self {
            exp,
            src,
            base: base_dir.unwrap_or_else(|| PathBuf::from(".")),
            overrides: Vec::new(),
        })
    }

    /// The built-in example experiment `name` (`coilc example` lists them).
    /// An example with data files (`ur5-table`'s URDF, `csv-trajectory`'s
    /// CSV) needs `dir`: the experiment and its files are written there
    /// (as `coilc example NAME --out DIR`) and loaded from it. With `dir`,
    /// any example is written and loaded that way.
    #[staticmethod]
    #[pyo3(signature = (name, dir=None))]
    fn example(name: &str, dir: Option<PathBuf>) -> PyResult<Self> {
        let ex = experiment::example(name).ok_or_else(|| {
            let names: Vec<&str> = experiment::examples().iter().map(|e| e.name).collect();
            value_err(format!(
                "name: no example `{name}` (examples: {})",
                names.join(", ")
            ))
        })?;
        let Some(dir) = dir else {
            if !ex.files.is_empty() {
                let files: Vec<&str> = ex.files.iter().map(|(f, _)| *f).collect();
                return Err(value_err(format!(
                    "dir: example `{name}` reads {} next to its file; pass dir=… to write them \
                     there and load it",
                    files.join(", ")
                )));
            }
            let (exp, src) =
                experiment::parse(&format!("<built-in {name}>"), ex.toml, &[]).map_err(problems)?;
            return Ok(Self {
                exp,
                src,
                base: PathBuf::from("."),
                overrides: Vec::new(),
            });
        };
        let written = ex
            .write_to(&dir)
            .map_err(|e| value_err(format!("dir: writing into {}: {e}", dir.display())))?;
        Self::from_toml(written[0].clone(), None)
    }

    /// The experiment as a dict (every default filled in).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &serde_json::to_value(&self.exp).map_err(value_err)?)
    }

    /// The experiment as TOML text (what `resolved.toml` holds).
    fn to_toml(&self) -> String {
        experiment::to_toml(&self.exp)
    }

    /// The experiment's name.
    #[getter]
    fn name(&self) -> String {
        self.exp.name.clone()
    }

    /// Builds the plan: raises `ExperimentError` with the lines `coilc
    /// check` prints, else returns what would run.
    fn check<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let plan = self.plan()?;
        let v = serde_json::json!({
            "name": plan.resolved.name,
            "dof": plan.dof(),
            "parts": plan.parts.iter().map(|p| p.key.clone()).collect::<Vec<_>>(),
            "runs": plan.jobs.len(),
            "duration_s": plan.reference.grid().duration(),
            "h_s": plan.reference.grid().h(),
            "mu_rad": plan.mu,
            "warnings": plan.warnings.iter().chain(&plan.model_warnings).collect::<Vec<_>>(),
        });
        json_to_py(py, &v)
    }

    /// Runs every part and method (on `threads` threads, default: all
    /// cores) with the GIL released; Ctrl-C stops the run (every job ends
    /// after the trial it is running) and raises `KeyboardInterrupt`.
    #[pyo3(signature = (progress=true, threads=None))]
    fn run(&self, py: Python<'_>, progress: bool, threads: Option<usize>) -> PyResult<RunResult> {
        let plan = self.plan()?;
        let cancel = AtomicBool::new(false);
        let done = AtomicUsize::new(0);
        let total: usize = plan.jobs.iter().map(|j| j.settings.trials()).sum();
        let mut interrupt: Option<PyErr> = None;
        let outcome = py.detach(|| {
            std::thread::scope(|s| {
                let h = s.spawn(|| {
                    let opts = RunOptions {
                        threads,
                        cancel: Some(&cancel),
                        ..RunOptions::default()
                    };
                    experiment::run_plan(&plan, &opts, |_, _| {
                        done.fetch_add(1, Ordering::Relaxed);
                    })
                });
                let mut shown = usize::MAX;
                while !h.is_finished() {
                    std::thread::sleep(Duration::from_millis(20));
                    Python::attach(|py| {
                        if interrupt.is_none() {
                            if let Err(e) = py.check_signals() {
                                cancel.store(true, Ordering::Relaxed);
                                interrupt = Some(e);
                            }
                        }
                        let d = done.load(Ordering::Relaxed);
                        if progress && d != shown {
                            shown = d;
                            let _ = py.import("sys").and_then(|sys| {
                                sys.getattr("stderr")?.call_method1(
                                    "write",
                                    (format!("\rcoilc: {d} trials run (at most {total})"),),
                                )
                            });
                        }
                    });
                }
                h.join()
            })
        });
        if progress {
            let _ = py
                .import("sys")
                .and_then(|sys| sys.getattr("stderr")?.call_method1("write", ("\n",)));
        }
        if let Some(e) = interrupt {
            return Err(e);
        }
        let outcome = outcome
            .map_err(|_| {
                CoilcError::new_err("the run panicked (a bug in coilc; please report it)")
            })?
            .map_err(lib_err)?;
        Ok(RunResult::new(&plan, outcome))
    }

    /// The robot-side learner for `method` (`"standard"`, `"bea"`,
    /// `"coilc"`) of part `part` (default: the main part).
    #[pyo3(signature = (method="coilc", part=None))]
    fn learner(&self, method: &str, part: Option<&str>) -> PyResult<Learner> {
        Learner::new(self.plan()?, method, part)
    }

    /// The simulated arm (the experiment's true model) for a robot-side
    /// loop driven from Python.
    fn plant(&self) -> PyResult<Plant> {
        let plan = self.plan()?;
        Ok(Plant::new(
            plan.truth.clone(),
            plan.reference.grid().h(),
            plan.sim.substeps,
        ))
    }

    /// The experiment's simulated arm as a MuJoCo model (MJCF text): the
    /// arm without its payload, the payload (`[arm] payload`) as a body on
    /// the last link, time step = the experiment's h; the keywords as
    /// `Model.to_mjcf`, and `friction=False` exports the arm with joint
    /// friction (damping and dry friction) off.
    #[pyo3(signature = (integrator="euler", joint_ranges=true, torque_limits=true, dry_friction=true, visual=true, friction=true))]
    fn mjcf(
        &self,
        integrator: &str,
        joint_ranges: bool,
        torque_limits: bool,
        dry_friction: bool,
        visual: bool,
        friction: bool,
    ) -> PyResult<String> {
        let mut plan = self.plan()?;
        if !friction {
            plan.unloaded_truth = plan.unloaded_truth.with_friction(false);
        }
        let opts = mjcf_options(
            plan.reference.grid().h(),
            integrator,
            joint_ranges,
            torque_limits,
            dry_friction,
            visual,
        )?;
        coilc::mjcf::experiment_mjcf(&plan, &opts).map_err(lib_value_err)
    }

    /// One of the experiment's arm models as a `Model`: `"truth"` (the
    /// simulated arm, payload merged into the last link) or `"estimate"`
    /// (the controller's model).
    #[pyo3(signature = (which="truth"))]
    fn model(&self, which: &str) -> PyResult<Model> {
        let plan = self.plan()?;
        match which {
            "truth" => Ok(Model::wrap(plan.truth)),
            "estimate" => Ok(Model::wrap(plan.estimate)),
            other => Err(value_err(format!(
                "which: `{other}` is not `truth` or `estimate`"
            ))),
        }
    }

    fn __repr__(&self) -> String {
        format!("Experiment({:?})", self.exp.name)
    }
}

// ---------------------------------------------------------------- results

struct Run {
    part: String,
    main: bool,
    delta_study: bool,
    r: experiment::RunResult,
}

/// The result of `Experiment.run()`.
#[pyclass(module = "coilc._coilc", name = "Result")]
struct RunResult {
    runs: Vec<Run>,
    dof: usize,
    wall_time_s: f64,
    // What `write` draws the results folder from.
    plan: Plan,
}

impl RunResult {
    fn new(plan: &Plan, outcome: Outcome) -> Self {
        let main = plan
            .parts
            .iter()
            .position(|p| p.key == experiment::MAIN_PART)
            .or_else(|| plan.parts.iter().position(|p| !p.delta_study));
        Self {
            plan: plan.clone(),
            dof: plan.dof(),
            wall_time_s: outcome.wall_time_s,
            runs: outcome
                .runs
                .into_iter()
                .map(|r| Run {
                    part: plan.parts[r.part].key.clone(),
                    main: Some(r.part) == main,
                    delta_study: plan.parts[r.part].delta_study,
                    r,
                })
                .collect(),
        }
    }

    fn find(&self, part: Option<&str>, method: &str, delta: Option<f64>) -> PyResult<&Run> {
        let hits: Vec<&Run> = self
            .runs
            .iter()
            .filter(|r| part.map_or(r.main, |p| r.part == p) && r.r.method.as_str() == method)
            .filter(|r| delta.is_none_or(|d| (r.r.delta - d).abs() <= 1e-12 * d.abs().max(1.0)))
            .collect();
        match hits.as_slice() {
            [one] => Ok(one),
            [] => Err(value_err(format!(
                "no run of method `{method}` in part `{}`{} (runs: {})",
                part.unwrap_or("<main>"),
                delta
                    .map(|d| format!(" with delta {d}"))
                    .unwrap_or_default(),
                self.runs
                    .iter()
                    .map(|r| format!("{}/{}", r.part, r.r.method.as_str()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
            _ => Err(value_err(format!(
                "part `{}` ran `{method}` for several deltas; pass delta=",
                part.unwrap_or("<main>")
            ))),
        }
    }
}

fn signal_array<'py>(
    py: Python<'py>,
    s: &Signal,
    rows: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let dof = s.dof();
    let data = s.as_slice()[..rows * dof].to_vec();
    PyArray1::from_vec(py, data).reshape([rows, dof])
}

#[pymethods]
impl RunResult {
    /// Writes the results folder `dir` exactly as `coilc run --out DIR`
    /// does (the same bytes, but for `provenance.json`'s command, date and
    /// wall time, and the report's header line): written beside `dir` and
    /// renamed into place; a folder an earlier coilc run wrote is replaced,
    /// any other non-empty folder refused. `command` (default: the Python
    /// command line) goes into `provenance.json`.
    #[pyo3(signature = (dir, command=None))]
    fn write(&self, py: Python<'_>, dir: PathBuf, command: Option<String>) -> PyResult<()> {
        let command = match command {
            Some(c) => c,
            None => python_command(py)?,
        };
        let outcome = Outcome {
            runs: self.runs.iter().map(|r| r.r.clone()).collect(),
            wall_time_s: self.wall_time_s,
        };
        let ctx = results::Ctx {
            plan: &self.plan,
            outcome: &outcome,
            command,
            date: coilc_report::provenance::utc_now(),
        };
        py.detach(|| {
            let staging = Staging::begin(&dir)?;
            results::write_all(staging.dir(), &ctx)?;
            staging.commit(&results::manifest(&ctx))
        })
        .map_err(report_err)
    }

    /// Wall time of the run, s.
    #[getter]
    fn wall_time_s(&self) -> f64 {
        self.wall_time_s
    }

    /// One dict per run: `part`, `method`, `delta_rad`, `eps_rad`, `main`,
    /// `delta_study`, `status` (`ok` or `diverged at trial L: …`),
    /// `diverged`, `first_accurate_trial` (None if never), `stayed_accurate`,
    /// `accuracy_lost_at_trial` (None if held), `robot_time_s`,
    /// `total_time_s`, `kept_trials`.
    fn runs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v: Vec<serde_json::Value> = self
            .runs
            .iter()
            .map(|r| {
                let s = &r.r.outcome.summary;
                serde_json::json!({
                    "part": r.part, "method": r.r.method.as_str(),
                    "delta_rad": r.r.delta, "eps_rad": r.r.eps,
                    "main": r.main, "delta_study": r.delta_study,
                    "status": r.r.outcome.status.to_string(),
                    "diverged": r.r.outcome.status.diverged(),
                    "first_accurate_trial": s.first_accurate_trial,
                    "stayed_accurate": s.stayed_accurate,
                    "accuracy_lost_at_trial": s.accuracy_lost_at_trial,
                    "robot_time_s": s.robot_time_s, "total_time_s": s.total_time_s,
                    "kept_trials": r.r.kept.iter().map(|k| k.trial).collect::<Vec<_>>(),
                })
            })
            .collect();
        json_to_py(py, &serde_json::Value::Array(v))
    }

    /// Per-trial metrics of one run as NumPy arrays (trial `l` at index
    /// `l`): `stop_time_s`, `max_error_rad` (sup ‖e‖₂), `min_bound_distance_rad`,
    /// `samples_outside`, `velocity_violations`, `saturated_samples` (n,),
    /// `max_error_joint_rad`, `rms_error_joint_rad` (n, dof), and
    /// `stop_reason` (list of str). `part=None` is the main part.
    #[pyo3(signature = (method, part=None, delta=None))]
    fn metrics<'py>(
        &self,
        py: Python<'py>,
        method: &str,
        part: Option<&str>,
        delta: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let r = self.find(part, method, delta)?;
        let t = &r.r.outcome.trials;
        let d = PyDict::new(py);
        let f = |g: &dyn Fn(&coilc::ilc::metrics::TrialMetrics) -> f64| {
            PyArray1::from_vec(py, t.iter().map(g).collect())
        };
        let c = |g: &dyn Fn(&coilc::ilc::metrics::TrialMetrics) -> usize| {
            PyArray1::from_vec(py, t.iter().map(|m| g(m) as i64).collect())
        };
        d.set_item(
            "trial",
            PyArray1::from_vec(
                py,
                (0..t.len() as i64)
                    .map(|l| l + r.r.outcome.first_trial as i64)
                    .collect(),
            ),
        )?;
        d.set_item("stop_time_s", f(&|m| m.stop_time))?;
        d.set_item("max_error_rad", f(&|m| m.max_error_norm))?;
        d.set_item("min_bound_distance_rad", f(&|m| m.min_bound_distance))?;
        d.set_item("samples_outside", c(&|m| m.samples_outside))?;
        d.set_item("velocity_violations", c(&|m| m.velocity_violations))?;
        d.set_item("saturated_samples", c(&|m| m.saturated_samples))?;
        let dof = self.dof;
        let per = |g: &dyn Fn(&coilc::ilc::metrics::TrialMetrics) -> &Vec<f64>| -> PyResult<Bound<'py, PyArray2<f64>>> {
            let v: Vec<f64> = t.iter().flat_map(|m| g(m).iter().copied()).collect();
            PyArray1::from_vec(py, v).reshape([t.len(), dof])
        };
        d.set_item("max_error_joint_rad", per(&|m| &m.max_error)?)?;
        d.set_item("rms_error_joint_rad", per(&|m| &m.rms_error)?)?;
        d.set_item(
            "stop_reason",
            PyList::new(py, t.iter().map(|m| m.reason.to_string()))?,
        )?;
        Ok(d)
    }

    /// A kept trial's samples: `t` (samples,), s; `q`, `qd` (rad, rad/s),
    /// `tau`, `u` (N·m), `e` (rad), each (samples, dof); `samples` is the
    /// number of recorded rows (the trial may have stopped early).
    #[pyo3(signature = (method, trial, part=None, delta=None))]
    fn trial<'py>(
        &self,
        py: Python<'py>,
        method: &str,
        trial: usize,
        part: Option<&str>,
        delta: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let r = self.find(part, method, delta)?;
        let k = r.r.kept.iter().find(|k| k.trial == trial).ok_or_else(|| {
            value_err(format!(
                "trial: trial {trial} was not kept (kept: {:?})",
                r.r.kept.iter().map(|k| k.trial).collect::<Vec<_>>()
            ))
        })?;
        let rec = &k.record;
        let n = rec.len();
        let d = PyDict::new(py);
        d.set_item("t", PyArray1::from_vec(py, rec.t()[..n].to_vec()))?;
        d.set_item("q", signal_array(py, rec.q(), n)?)?;
        d.set_item("qd", signal_array(py, rec.qd(), n)?)?;
        d.set_item("tau", signal_array(py, rec.tau(), n)?)?;
        d.set_item("u", signal_array(py, rec.u(), n)?)?;
        d.set_item("e", signal_array(py, rec.e(), n)?)?;
        d.set_item("stop_time_s", rec.stop_time())?;
        d.set_item("stop_reason", rec.reason().to_string())?;
        Ok(d)
    }

    /// Every trial of every run as a pandas DataFrame (one row per trial;
    /// needs pandas).
    fn trials_frame<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = py.import("pandas").map_err(|_| {
            pyo3::exceptions::PyImportError::new_err(
                "trials_frame needs pandas (pip install pandas)",
            )
        })?;
        let rows = PyList::empty(py);
        for r in &self.runs {
            for (l, m) in r.r.outcome.trials.iter().enumerate() {
                let d = PyDict::new(py);
                d.set_item("part", &r.part)?;
                d.set_item("method", r.r.method.as_str())?;
                d.set_item("delta_rad", r.r.delta)?;
                d.set_item("trial", l + r.r.outcome.first_trial)?;
                d.set_item("stop_time_s", m.stop_time)?;
                d.set_item("stop_reason", m.reason.to_string())?;
                d.set_item("max_error_rad", m.max_error_norm)?;
                d.set_item("min_bound_distance_rad", m.min_bound_distance)?;
                d.set_item("samples_outside", m.samples_outside)?;
                d.set_item("velocity_violations", m.velocity_violations)?;
                d.set_item("saturated_samples", m.saturated_samples)?;
                rows.append(d)?;
            }
        }
        pd.getattr("DataFrame")?.call1((rows,))
    }
}

/// Two (dof,) arrays: a state (q, q̇).
type Pair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

// ---------------------------------------------------------------- robot side

fn vec_arg(obj: &Bound<'_, PyAny>, name: &str, dof: usize) -> PyResult<Vec<f64>> {
    let g = arg(obj, name)?;
    if g.shape() != [dof] {
        return Err(value_err(format!(
            "{name}: expected shape ({dof},), got {:?}",
            g.shape()
        )));
    }
    let v = view(&g).into_owned();
    check_finite(name, &v, dof, false)?;
    Ok(v)
}

/// A `(dof,)` state argument that may hold non-finite values (the stop
/// check must *stop* on them, not raise).
fn state_arg(obj: &Bound<'_, PyAny>, name: &str, dof: usize) -> PyResult<Vec<f64>> {
    let g = arg(obj, name)?;
    if g.shape() != [dof] {
        return Err(value_err(format!(
            "{name}: expected shape ({dof},), got {:?}",
            g.shape()
        )));
    }
    Ok(view(&g).into_owned())
}

fn session_err(e: SessionError) -> PyErr {
    match e.kind() {
        ErrorKind::Io => pyo3::exceptions::PyOSError::new_err(e.to_string()),
        ErrorKind::State => CoilcError::new_err(e.to_string()),
        _ => value_err(e),
    }
}

/// The robot side of one method of an experiment: a thin wrapper of the
/// library's `coilc::robot::Session` (the same state machine as the C
/// ABI's `coilc_session`) plus the computed-torque feedback on the
/// controller's estimate.
///
/// A driver's loop, per trial: `begin_trial()`; for k = 0, 1, …: read
/// (q, q̇), `reason = check(k, q, qd)` (stop when not None; the first stop
/// is latched and a non-finite value is a stop), `tau = torque(k, q, qd)`,
/// apply it, `push(k, q, qd, qdd, tau)` (refused unless `check(k)` said go
/// on); then `finish(stop_time_s)` and `update()` (once per trial). COILC
/// and braking stop one sample ahead (the predictive stop), so no measured
/// sample lies outside the box.
#[pyclass(module = "coilc._coilc", name = "Learner")]
struct Learner {
    plan: Plan,
    session: RobotSession,
    data: Data,
    mu: f64,
    // per-sample scratch (the loop allocates nothing in Rust)
    acc: Vec<f64>,
}

impl Learner {
    fn new(plan: Plan, method: &str, part: Option<&str>) -> PyResult<Self> {
        let pi = match part {
            Some(p) => plan.parts.iter().position(|x| x.key == p).ok_or_else(|| {
                value_err(format!(
                    "part: no part `{p}` (parts: {})",
                    plan.parts
                        .iter()
                        .map(|x| x.key.clone())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })?,
            None => plan
                .parts
                .iter()
                .position(|p| p.key == experiment::MAIN_PART)
                .or_else(|| plan.parts.iter().position(|p| !p.delta_study))
                .unwrap_or(0),
        };
        let job = plan
            .jobs
            .iter()
            .find(|j| j.part == pi && j.method.as_str() == method)
            .ok_or_else(|| {
                value_err(format!(
                    "method: part `{}` does not run `{method}`",
                    plan.parts[pi].key
                ))
            })?;
        let settings = job.settings.clone();
        let dof = plan.dof();
        let mut session = RobotSession::new(plan.reference.clone()).map_err(session_err)?;
        session
            .set_rule(settings.rule().clone())
            .map_err(session_err)?;
        session
            .set_law(settings.law().clone(), Some(&plan.estimate))
            .map_err(session_err)?;
        let data = Data::new(&plan.estimate);
        Ok(Self {
            mu: settings.mu(),
            session,
            data,
            acc: vec![0.0; dof],
            plan,
        })
    }

    fn grid(&self) -> TimeGrid {
        self.plan.reference.grid()
    }
}

#[pymethods]
impl Learner {
    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.plan.dof()
    }
    /// Sample period h, s.
    #[getter]
    fn h(&self) -> f64 {
        self.grid().h()
    }
    /// Number of grid intervals N (samples k = 0 … N).
    #[getter]
    fn intervals(&self) -> usize {
        self.grid().intervals()
    }
    /// The accuracy μ, rad: a trial is accurate when it ran to T with sup ‖e‖₂ ≤ μ.
    #[getter]
    fn mu(&self) -> f64 {
        self.mu
    }
    /// The next trial's index (0-based; advanced by `update`).
    #[getter]
    fn trial(&self) -> usize {
        self.session.trial()
    }
    /// Whether COILC and braking stop one sample ahead (default True).
    #[getter]
    fn predictive(&self) -> bool {
        self.session.predictive()
    }
    /// Turns the predictive stop on or off (not while a trial is open).
    #[setter]
    fn set_predictive(&mut self, on: bool) -> PyResult<()> {
        self.session.set_predictive(on).map_err(session_err)
    }
    /// Makes the COILC or braking rule also stop when a point of the arm
    /// reaches its workspace region: `toml_text` is one or more
    /// `[[workspace]]` tables in the experiment file's format (`name`,
    /// `frame`, `point_m`, `halfspace = [{ normal, offset_m }]` or
    /// `box_min_m`/`box_max_m` with `keep`; base frame, m), the frames
    /// resolved on the controller's estimate model. Replaces the rule's
    /// workspace constraints (those of the experiment's `[[workspace]]`
    /// tables too); `check` then returns `"workspace:NAME@FRAME"` on a
    /// stop. ValueError (naming the frame, key or line) for a bad table,
    /// an unknown frame, or a standard/BEA learner; CoilcError during a
    /// trial. On error nothing changes. The same call as C's
    /// `coilc_session_set_workspace`.
    fn set_workspace(&mut self, toml_text: &str) -> PyResult<()> {
        self.session
            .set_workspace_toml(&self.plan.estimate, toml_text)
            .map_err(session_err)
    }
    /// The workspace constraints the rule stops on, `NAME@FRAME` each, in
    /// evaluation order (along the chain).
    #[getter]
    fn workspace(&self) -> Vec<String> {
        self.session
            .rule()
            .map(|r| {
                r.workspace()
                    .constraints()
                    .map(|c| c.tag().to_string())
                    .collect()
            })
            .unwrap_or_default()
    }
    /// The constraint box `(q_min, q_max)`, rad, each (dof,).
    #[getter]
    fn bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        (
            PyArray1::from_slice(py, self.plan.bounds.q_min()),
            PyArray1::from_slice(py, self.plan.bounds.q_max()),
        )
    }
    /// The reference: `t` (N+1,), s; `q`, `qd`, `qdd` (N+1, dof).
    fn reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.plan.reference;
        let n = self.grid().samples();
        let d = PyDict::new(py);
        d.set_item(
            "t",
            PyArray1::from_vec(py, (0..n).map(|k| self.grid().time(k)).collect()),
        )?;
        d.set_item("q", signal_array(py, r.q(), n)?)?;
        d.set_item("qd", signal_array(py, r.qd(), n)?)?;
        d.set_item("qdd", signal_array(py, r.qdd(), n)?)?;
        Ok(d)
    }
    /// The learned feedforward u, (N, dof), N·m (row k is applied on [t_k, t_k+1)).
    #[getter]
    fn u<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let u = self.session.input();
        signal_array(py, u, u.samples())
    }
    /// Starts a trial (refused while the last one is finished but not
    /// learned: `update()` it first).
    fn begin_trial(&mut self) -> PyResult<()> {
        self.session.begin_trial().map_err(session_err)
    }
    /// Drops the open trial (running, or finished and not learned) without
    /// learning from it: an operator stop, a fault. The input and trial
    /// index stay.
    fn abort_trial(&mut self) -> PyResult<()> {
        self.session.abort_trial().map_err(session_err)
    }
    /// The stop monitor at sample k (the next one to push): None to go on,
    /// else why the trial must stop now (`"position_max:2"`, …). The first
    /// stop is latched (later checks repeat it); a NaN or infinite value
    /// returns `"non_finite:J"`. `q` (rad), `qd` (rad/s), (dof,).
    fn check(
        &mut self,
        k: usize,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
    ) -> PyResult<Option<String>> {
        let dof = self.plan.dof();
        let (q, qd) = (state_arg(q, "q", dof)?, state_arg(qd, "qd", dof)?);
        match self.session.check(k, &q, &qd).map_err(session_err)? {
            Verdict::Stop(why) => Ok(Some(why.to_string())),
            Verdict::Continue => Ok(None),
        }
    }
    /// The torque at sample k: computed-torque feedback on the estimate
    /// model plus the learned feedforward, N·m, (dof,).
    fn torque<'py>(
        &mut self,
        py: Python<'py>,
        k: usize,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let dof = self.plan.dof();
        let n = self.grid().intervals();
        if k > n {
            return Err(value_err(format!(
                "k: sample {k} is past the trial's last sample {n}"
            )));
        }
        let (q, qd) = (vec_arg(q, "q", dof)?, vec_arg(qd, "qd", dof)?);
        let r = &self.plan.reference;
        let c = &self.plan.controller;
        for j in 0..dof {
            let e = r.q().get(k, j) - q[j];
            self.acc[j] = r.qdd().get(k, j) + c.kd[j] * (r.qd().get(k, j) - qd[j]) + c.kp[j] * e;
        }
        let mut tau = vec![0.0; dof];
        self.session.input_at(k, &mut tau).map_err(session_err)?;
        let fb = coilc::rnea(&self.plan.estimate, &mut self.data, &q, &qd, &self.acc)
            .map_err(lib_err)?;
        for (t, f) in tau.iter_mut().zip(fb) {
            *t += f;
        }
        Ok(PyArray1::from_vec(py, tau))
    }
    /// Records sample k (refused unless `check(k)` said go on and no stop
    /// is latched): `q`, `qd`, `qdd` (None when not measured) and the
    /// applied `tau` (dof,); the feedforward and the error are filled in.
    #[pyo3(signature = (k, q, qd, qdd, tau))]
    fn push(
        &mut self,
        k: usize,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        qdd: Option<&Bound<'_, PyAny>>,
        tau: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let dof = self.plan.dof();
        let n = self.grid().intervals();
        if k > n {
            return Err(value_err(format!(
                "k: sample {k} is past the trial's last sample {n}"
            )));
        }
        let (q, qd, tau) = (
            vec_arg(q, "q", dof)?,
            vec_arg(qd, "qd", dof)?,
            vec_arg(tau, "tau", dof)?,
        );
        let qdd = qdd.map(|a| vec_arg(a, "qdd", dof)).transpose()?;
        self.session
            .push(k, &q, &qd, qdd.as_deref(), &tau)
            .map_err(session_err)
    }
    /// Ends the trial. `stop_time_s` is the driver's end time, s: the
    /// latched stop's sample time, `T` for a full trial, or the last pushed
    /// sample's time for a trial cut short; it is checked against the grid
    /// (within h/4 of a sample) and against the session. Returns sup ‖e‖₂
    /// of the trial, rad.
    fn finish(&mut self, stop_time_s: f64) -> PyResult<f64> {
        let k = self.session.sample_of(stop_time_s).map_err(session_err)?;
        let t = self.session.finish_at(k).map_err(session_err)?;
        Ok(t.max_error_rad)
    }
    /// Whether the finished trial is accurate: it ran to T (no stop, every
    /// sample pushed) and sup ‖e‖₂ ≤ μ.
    fn accurate(&self) -> bool {
        self.session
            .last_trial()
            .is_some_and(|t| t.accurate(self.mu))
    }
    /// The update between trials (once per finished trial): the learning
    /// law turns the record into the next feedforward; on any error the
    /// old feedforward stays.
    fn update(&mut self, py: Python<'_>) -> PyResult<()> {
        let s = &mut self.session;
        py.detach(|| s.update()).map_err(session_err)
    }
    /// The learning state as JSON text.
    fn state_json(&self) -> PyResult<String> {
        self.session.to_json().map_err(session_err)
    }
    /// Saves the learning state to `path` atomically: a new file beside
    /// it, synced, renamed over `path`, folder synced — a crash leaves the
    /// old file or the new one, never half of one.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.session.save(&path).map_err(session_err)
    }
    /// Loads a learning state saved by `save`: refused (ValueError naming
    /// the file and the difference) when it belongs to another arm, grid,
    /// law, stop rule, trajectory or weighting model, or its trial index
    /// does not match its history; the next trial continues from it.
    fn load(&mut self, path: PathBuf) -> PyResult<()> {
        self.session.load(&path).map_err(session_err)
    }
}

/// A simulated arm stepped one sample at a time: RK4 with `substeps`
/// sub-steps per sample on the true model, the torque held over the
/// sample (zero-order hold) — the simulator's integrator, without its
/// stop-time bisection (a driver stops at the sample its monitor flags).
#[pyclass(module = "coilc._coilc", name = "Plant")]
struct Plant {
    model: CModel,
    data: Data,
    h: f64,
    substeps: usize,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

impl Plant {
    fn new(model: CModel, h: f64, substeps: usize) -> Self {
        let dof = model.dof();
        let data = Data::new(&model);
        Self {
            model,
            data,
            h,
            substeps: substeps.max(1),
            q: vec![0.0; dof],
            qd: vec![0.0; dof],
            qdd: vec![0.0; dof],
        }
    }
    fn f(&mut self, q: &[f64], qd: &[f64], tau: &[f64]) -> coilc::Result<Vec<f64>> {
        Ok(coilc::aba(&self.model, &mut self.data, q, qd, tau)?.to_vec())
    }
}

#[pymethods]
impl Plant {
    /// Puts the arm at rest-or-moving state (q, q̇), rad and rad/s, (dof,).
    fn reset(&mut self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<()> {
        let dof = self.model.dof();
        self.q = vec_arg(q, "q", dof)?;
        self.qd = vec_arg(qd, "qd", dof)?;
        self.qdd = vec![0.0; dof];
        Ok(())
    }
    /// The state `(q, qd)` (rad, rad/s), each (dof,).
    fn state<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        (
            PyArray1::from_slice(py, &self.q),
            PyArray1::from_slice(py, &self.qd),
        )
    }
    /// The acceleration at the start of the last step, rad/s², (dof,).
    fn qdd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.qdd)
    }
    /// Applies `tau` (N·m, (dof,)) for one sample h; returns the new (q, qd).
    fn step<'py>(&mut self, py: Python<'py>, tau: &Bound<'py, PyAny>) -> PyResult<Pair<'py>> {
        let dof = self.model.dof();
        let tau = vec_arg(tau, "tau", dof)?;
        let dt = self.h / self.substeps as f64;
        for s in 0..self.substeps {
            let (q, qd) = (self.q.clone(), self.qd.clone());
            let a1 = self.f(&q, &qd, &tau).map_err(lib_err)?;
            if s == 0 {
                self.qdd.copy_from_slice(&a1);
            }
            let at = |x: &[f64], k: &[f64], c: f64| -> Vec<f64> {
                x.iter().zip(k).map(|(a, b)| a + c * b).collect()
            };
            let q2 = at(&q, &qd, dt / 2.0);
            let v2 = at(&qd, &a1, dt / 2.0);
            let a2 = self.f(&q2, &v2, &tau).map_err(lib_err)?;
            let q3 = at(&q, &v2, dt / 2.0);
            let v3 = at(&qd, &a2, dt / 2.0);
            let a3 = self.f(&q3, &v3, &tau).map_err(lib_err)?;
            let q4 = at(&q, &v3, dt);
            let v4 = at(&qd, &a3, dt);
            let a4 = self.f(&q4, &v4, &tau).map_err(lib_err)?;
            for j in 0..dof {
                self.q[j] = q[j] + dt / 6.0 * (qd[j] + 2.0 * v2[j] + 2.0 * v3[j] + v4[j]);
                self.qd[j] = qd[j] + dt / 6.0 * (a1[j] + 2.0 * a2[j] + 2.0 * a3[j] + a4[j]);
            }
            if let Some(j) = (0..dof).find(|&j| !(self.q[j].is_finite() && self.qd[j].is_finite()))
            {
                return Err(CoilcError::new_err(format!(
                    "the simulation diverged at joint {}",
                    j + 1
                )));
            }
        }
        Ok(self.state(py))
    }
}

// ---------------------------------------------------------------- sweeps

fn report_err(e: anyhow::Error) -> PyErr {
    CoilcError::new_err(format!("{e:#}"))
}

/// `python` and `sys.argv`, as a shell would quote them (for
/// `provenance.json`).
fn python_command(py: Python<'_>) -> PyResult<String> {
    let argv: Vec<String> = py
        .import("sys")?
        .getattr("argv")
        .and_then(|a| a.extract())
        .unwrap_or_default();
    Ok(coilc_report::provenance::command_line(
        std::iter::once("python".to_string()).chain(argv),
    ))
}

/// Runs `f` with the GIL released on a scoped thread, checking for Ctrl-C
/// every 20 ms: a signal sets `cancel` (the runner stops after the work in
/// flight) and is returned beside `f`'s result.
fn with_signals<T: Send>(
    py: Python<'_>,
    cancel: &AtomicBool,
    f: impl FnOnce() -> T + Send,
) -> PyResult<(T, Option<PyErr>)> {
    let mut interrupt: Option<PyErr> = None;
    let r = py.detach(|| {
        std::thread::scope(|s| {
            let h = s.spawn(f);
            while !h.is_finished() {
                std::thread::sleep(Duration::from_millis(20));
                Python::attach(|py| {
                    if interrupt.is_none() {
                        if let Err(e) = py.check_signals() {
                            cancel.store(true, Ordering::Relaxed);
                            interrupt = Some(e);
                        }
                    }
                });
            }
            h.join()
        })
    });
    let r =
        r.map_err(|_| CoilcError::new_err("a sweep panicked (a bug in coilc; please report it)"))?;
    Ok((r, interrupt))
}

/// One journal row as a dict: `scenario`, `redraws` (int), the swept keys
/// (text), then the result columns typed.
fn row_dict<'py>(
    py: Python<'py>,
    info: &experiment::ScenarioInfo,
    cols: &[String],
    m: &experiment::MethodRow,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("scenario", info.index)?;
    d.set_item("redraws", info.redraws)?;
    for (c, v) in cols.iter().zip(&info.values) {
        d.set_item(c, v)?;
    }
    d.set_item("method", &m.method)?;
    d.set_item("first_accurate_trial", m.first_accurate_trial)?;
    d.set_item("robot_time_s", m.robot_time_s)?;
    d.set_item("violations", m.violations)?;
    d.set_item("velocity_violations", m.velocity_violations)?;
    d.set_item("workspace_violations", m.workspace_violations)?;
    d.set_item("early_stops", m.early_stops)?;
    d.set_item("final_max_error_rad", m.final_max_error_rad)?;
    d.set_item("stalled", m.stalled)?;
    d.set_item("status", &m.status)?;
    Ok(d)
}

/// A journal line's result columns back as a [`experiment::MethodRow`]
/// (numbers are written in shortest round-trip form, so they read back
/// exactly).
fn parse_row(cells: &[String], at: usize) -> Option<experiment::MethodRow> {
    let c = |k: usize| cells.get(at + k).map(String::as_str);
    let opt_f = |k: usize| -> Option<Option<f64>> {
        match c(k)? {
            "" => Some(None),
            t => t.parse().ok().map(Some),
        }
    };
    Some(experiment::MethodRow {
        method: c(0)?.to_string(),
        first_accurate_trial: match c(1)? {
            "" => None,
            t => Some(t.parse().ok()?),
        },
        // Not a journal column either (only `coilc tune` reads it).
        accuracy_lost_at_trial: None,
        robot_time_s: opt_f(2)?,
        violations: c(3)?.parse().ok()?,
        velocity_violations: c(4)?.parse().ok()?,
        early_stops: c(5)?.parse().ok()?,
        // Not a journal column (and not in the rows `row_dict` makes).
        saturated_samples: 0,
        final_max_error_rad: opt_f(6)?,
        stalled: c(7)?.parse().ok()?,
        status: c(8)?.to_string(),
        // The last journal column, present only with [[workspace]] tables.
        workspace_violations: match c(9) {
            None => 0,
            Some(t) => t.parse().ok()?,
        },
    })
}

/// The rows of a sweep folder's journal (`scenarios.csv`), in its order.
fn journal_rows<'py>(py: Python<'py>, dir: &Path, cols: &[String]) -> PyResult<Bound<'py, PyList>> {
    let path = dir.join(sweep_dir::JOURNAL);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| CoilcError::new_err(format!("reading {}: {e}", path.display())))?;
    let rows = PyList::empty(py);
    for (n, line) in text.lines().enumerate().skip(1) {
        let cells = sweep_dir::split_csv(line);
        let bad =
            || CoilcError::new_err(format!("{}:{}: not a journal row", path.display(), n + 1));
        let index = cells.first().and_then(|i| i.parse().ok()).ok_or_else(bad)?;
        let at = 1 + cols.len();
        let info = experiment::ScenarioInfo {
            index,
            values: cells.get(1..at).ok_or_else(bad)?.to_vec(),
            redraws: cells.get(at).and_then(|r| r.parse().ok()).ok_or_else(bad)?,
        };
        let m = parse_row(&cells, at + 1).ok_or_else(bad)?;
        rows.append(row_dict(py, &info, cols, &m)?)?;
    }
    Ok(rows)
}

/// Runs the experiment's `[sweep]` section on `threads` threads (default
/// all cores; the GIL released; Ctrl-C ends the sweep after the scenarios
/// in flight and raises `KeyboardInterrupt`) — the runner `coilc sweep`
/// uses. `shard=(i, n)` runs only the scenarios with `index mod n = i`.
///
/// With `out=DIR` it writes the folder `coilc sweep --out DIR` writes (the
/// same bytes, but for `provenance.json`; `resume=True` continues a sweep
/// in DIR, as `--resume`) and returns the rows of its journal; without,
/// it writes nothing. The rows: one dict per (scenario, method) in
/// scenario order with `scenario`, `redraws`, the swept keys (as the
/// journal writes them, text), `method`, `first_accurate_trial`,
/// `robot_time_s`, `violations`, `velocity_violations`, `early_stops`,
/// `final_max_error_rad`, `stalled`, `status` — `pandas.DataFrame(rows)`
/// makes it a frame.
#[pyfunction]
#[pyo3(signature = (experiment, threads=None, shard=None, out=None, resume=false))]
fn sweep<'py>(
    py: Python<'py>,
    experiment: &Experiment,
    threads: Option<usize>,
    shard: Option<(usize, usize)>,
    out: Option<PathBuf>,
    resume: bool,
) -> PyResult<Bound<'py, PyList>> {
    let sw = experiment::sweep::Sweep::parse(
        &experiment.src.origin,
        &experiment.src.text,
        &experiment.overrides,
        &experiment.base,
    )
    .map_err(problems)?;
    let cols = sw.columns();
    let cancel = AtomicBool::new(false);
    if let Some(dir) = out {
        let command = python_command(py)?;
        let quiet = |_: experiment::StudyProgress| {};
        let (r, interrupt) = with_signals(py, &cancel, || {
            sweep_dir::run(
                &sw,
                &sweep_dir::SweepOptions {
                    dir: &dir,
                    shard,
                    resume,
                    threads,
                    cancel: &cancel,
                    progress: &quiet,
                    command: &command,
                },
            )
        })?;
        if let Some(e) = interrupt {
            return Err(e);
        }
        r.map_err(report_err)?;
        return journal_rows(py, &dir, &cols);
    }
    let found = std::sync::Mutex::new(Vec::new());
    let opts = experiment::StudyOptions {
        threads,
        shard,
        cancel: Some(&cancel),
        ..Default::default()
    };
    let (r, interrupt) = with_signals(py, &cancel, || {
        experiment::run_sweep::<_, coilc::Error, _, _>(
            &sw,
            &opts,
            |s| {
                if let Ok(mut f) = found.lock() {
                    f.push((s.info, s.rows));
                }
                Ok(())
            },
            |_| {},
        )
    })?;
    if let Some(e) = interrupt {
        return Err(e);
    }
    r.map_err(lib_err)?;
    let mut found = found
        .into_inner()
        .map_err(|_| CoilcError::new_err("a sweep worker panicked (a bug in coilc)"))?;
    found.sort_by_key(|(info, _)| info.index);
    let rows = PyList::empty(py);
    for (info, ms) in &found {
        for m in ms {
            rows.append(row_dict(py, info, &cols, m)?)?;
        }
    }
    Ok(rows)
}

/// Merges the folders of every shard of one sweep (`coilc.sweep(...,
/// shard=(i, n), out=DIR_i)` or `coilc sweep --shard`) into `out` (absent
/// or empty): the folder one unsharded sweep writes, as `coilc merge`.
/// Returns the number of scenarios merged.
#[pyfunction]
fn merge(py: Python<'_>, dirs: Vec<PathBuf>, out: PathBuf) -> PyResult<usize> {
    let command = python_command(py)?;
    let (_, scenarios, _) = py
        .detach(|| sweep_dir::merge(&dirs, &out, &command))
        .map_err(report_err)?;
    Ok(scenarios)
}

// ---------------------------------------------------------------- benchmarks

/// Benchmark helper (not API): the bare Rust loop `coilc::rnea` over the
/// `n` states of C-contiguous `(n, dof)` arrays, GIL released; returns the
/// median over `repeats` of the loop's wall time, s. `bench/bench.py`
/// compares `Model.rnea` on a batch with it.
#[pyfunction]
fn _bench_rnea_loop(
    py: Python<'_>,
    model: &Model,
    q: &Bound<'_, PyAny>,
    qd: &Bound<'_, PyAny>,
    qdd: &Bound<'_, PyAny>,
    repeats: usize,
) -> PyResult<f64> {
    let (q, qd, qdd) = (arg(q, "q")?, arg(qd, "qd")?, arg(qdd, "qdd")?);
    let (q, qd, qdd) = (view(&q), view(&qd), view(&qdd));
    let dof = model.model.dof();
    if dof == 0 || q.len() % dof != 0 || qd.len() != q.len() || qdd.len() != q.len() {
        return Err(value_err("q, qd, qdd: expected three (n, dof) arrays"));
    }
    let m = &model.model;
    let times = py.detach(|| {
        let mut data = Data::new(m);
        let mut out = vec![0.0; q.len()];
        let mut times = Vec::with_capacity(repeats.max(1));
        for _ in 0..repeats.max(1) {
            let start = std::time::Instant::now();
            for k in 0..q.len() / dof {
                let r = k * dof..(k + 1) * dof;
                let tau =
                    coilc::rnea(m, &mut data, &q[r.clone()], &qd[r.clone()], &qdd[r.clone()])?;
                out[r].copy_from_slice(tau);
            }
            times.push(start.elapsed().as_secs_f64());
            std::hint::black_box(&out);
        }
        times.sort_by(f64::total_cmp);
        Ok::<_, coilc::Error>(times[times.len() / 2])
    });
    times.map_err(lib_err)
}

// ---------------------------------------------------------------- module

#[pymodule]
fn _coilc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ExperimentError", m.py().get_type::<ExperimentError>())?;
    m.add("CoilcError", m.py().get_type::<CoilcError>())?;
    m.add_class::<Model>()?;
    m.add_class::<PyData>()?;
    m.add_class::<Experiment>()?;
    m.add_class::<RunResult>()?;
    m.add_class::<Learner>()?;
    m.add_class::<Plant>()?;
    m.add_function(wrap_pyfunction!(_bench_rnea_loop, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    Ok(())
}
