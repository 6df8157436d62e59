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
use std::time::Duration;

use coilc::experiment::{self, Experiment as Exp, Outcome, Plan, RunOptions, Source};
use coilc::ilc::{
    LawWorkspace, LearningLaw, LearningState as LState, StopMonitor, StopReason, TrialRecord,
    Verdict,
};
use coilc::{Data, Model as CModel, Signal, TimeGrid};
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

    fn __repr__(&self) -> String {
        format!("Model({:?}, dof={})", self.model.name(), self.model.dof())
    }

    /// Inverse dynamics τ = M(q)q̈ + C(q,q̇)q̇ + g(q) + τ_f(q̇), N·m.
    ///
    /// `q` (rad), `qd` (rad/s), `qdd` (rad/s²): shape (dof,) or (n, dof);
    /// returns τ of the same shape (into `out` when given).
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
    ///
    /// `q` (rad), `qd` (rad/s), `tau` (N·m): shape (dof,) or (n, dof);
    /// returns q̈ of the same shape.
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

    /// Joint-space mass matrix M(q) (with armature), kg·m².
    ///
    /// `q` (rad): (dof,) → (dof, dof), or (n, dof) → (n, dof, dof).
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

    /// Gravity torque g(q) (the torque that holds the arm still), N·m.
    ///
    /// `q` (rad): (dof,) or (n, dof); returns the same shape.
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
    ///
    /// `q` (rad), `qd` (rad/s): (dof,) or (n, dof); returns the same shape.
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

    /// Tool pose world ← tool as a 4×4 homogeneous matrix (translation in m).
    ///
    /// `q` (rad): (dof,) → (4, 4), or (n, dof) → (n, 4, 4).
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
    #[staticmethod]
    fn example(name: &str) -> PyResult<Self> {
        let ex = experiment::example(name).ok_or_else(|| {
            let names: Vec<&str> = experiment::examples().iter().map(|e| e.name).collect();
            value_err(format!(
                "name: no example `{name}` (examples: {})",
                names.join(", ")
            ))
        })?;
        let (exp, src) =
            experiment::parse(&format!("<built-in {name}>"), ex.toml, &[]).map_err(problems)?;
        Ok(Self {
            exp,
            src,
            base: PathBuf::from("."),
            overrides: Vec::new(),
        })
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
}

impl RunResult {
    fn new(plan: &Plan, outcome: Outcome) -> Self {
        let main = plan
            .parts
            .iter()
            .position(|p| p.key == experiment::MAIN_PART)
            .or_else(|| plan.parts.iter().position(|p| !p.delta_study));
        Self {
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
            .filter(|r| delta.map_or(true, |d| (r.r.delta - d).abs() <= 1e-12 * d.abs().max(1.0)))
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
    /// Wall time of the run, s.
    #[getter]
    fn wall_time_s(&self) -> f64 {
        self.wall_time_s
    }

    /// One dict per run: `part`, `method`, `delta_rad`, `eps_rad`, `main`,
    /// `delta_study`, `first_accurate_trial` (None if never), `robot_time_s`,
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
                    "first_accurate_trial": s.first_accurate_trial,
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

/// The robot side of one method of an experiment: the stop monitor, the
/// trial record, the computed-torque feedback on the estimate, the
/// learning update between trials and the learning state (save / load).
///
/// A driver's loop, per trial: `begin_trial()`; for k = 0, 1, …: read
/// (q, q̇), `reason = check(k, q, qd)` (stop when not None), `tau =
/// torque(k, q, qd)`, apply it, `push(k, q, qd, qdd, tau)`; then
/// `finish(stop_time)` and `update()`.
#[pyclass(module = "coilc._coilc", name = "Learner")]
struct Learner {
    plan: Plan,
    monitor: StopMonitor,
    law: LearningLaw,
    ws: LawWorkspace,
    record: TrialRecord,
    u0: Signal,
    u: Signal,
    state: LState,
    data: Data,
    mu: f64,
    stop: Option<StopReason>,
    // per-sample scratch (the loop allocates nothing in Rust)
    acc: Vec<f64>,
    e: Vec<f64>,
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
        let grid = plan.reference.grid();
        let dof = plan.dof();
        let law = settings.law().clone();
        let monitor = StopMonitor::new(settings.rule(), &plan.reference).map_err(lib_err)?;
        let ws =
            LawWorkspace::with_estimate(&law, &plan.reference, &plan.estimate).map_err(lib_err)?;
        let record = TrialRecord::new(grid, dof).map_err(lib_err)?;
        let u0 = Signal::zeros(grid.intervals(), dof);
        let u = u0.clone();
        let state = LState::new(0, &u, &law, grid).map_err(lib_err)?;
        let data = Data::new(&plan.estimate);
        Ok(Self {
            mu: settings.mu(),
            monitor,
            law,
            ws,
            record,
            u0,
            u,
            state,
            data,
            stop: None,
            acc: vec![0.0; dof],
            e: vec![0.0; dof],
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
    /// The accuracy μ, rad: a trial is accurate when it completes with sup ‖e‖₂ ≤ μ.
    #[getter]
    fn mu(&self) -> f64 {
        self.mu
    }
    /// The next trial's index (0-based; advanced by `update`).
    #[getter]
    fn trial(&self) -> usize {
        self.state.trial()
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
        signal_array(py, &self.u, self.u.samples())
    }
    /// Starts a trial: clears the record.
    fn begin_trial(&mut self) {
        self.record.clear();
        self.stop = None;
    }
    /// The stop monitor at sample k: None to go on, else why the trial
    /// must stop now (`"position_max:2"`, …). `q` (rad), `qd` (rad/s), (dof,).
    fn check(
        &mut self,
        k: usize,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
    ) -> PyResult<Option<String>> {
        let dof = self.plan.dof();
        let (q, qd) = (vec_arg(q, "q", dof)?, vec_arg(qd, "qd", dof)?);
        match self.monitor.check(k, &q, &qd).map_err(lib_err)? {
            Verdict::Stop(why) => {
                self.stop = Some(why);
                Ok(Some(why.to_string()))
            }
            _ => Ok(None),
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
            self.e[j] = r.q().get(k, j) - q[j];
            self.acc[j] =
                r.qdd().get(k, j) + c.kd[j] * (r.qd().get(k, j) - qd[j]) + c.kp[j] * self.e[j];
        }
        let fb = coilc::rnea(&self.plan.estimate, &mut self.data, &q, &qd, &self.acc)
            .map_err(lib_err)?;
        let uk = self.u.sample(k.min(n - 1));
        let tau: Vec<f64> = fb.iter().zip(uk).map(|(a, b)| a + b).collect();
        Ok(PyArray1::from_vec(py, tau))
    }
    /// Records sample k (at t = k·h): `q`, `qd`, `qdd` and the applied
    /// `tau` (dof,); the feedforward and the error are filled in.
    fn push(
        &mut self,
        k: usize,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        qdd: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let dof = self.plan.dof();
        let n = self.grid().intervals();
        if k > n {
            return Err(value_err(format!(
                "k: sample {k} is past the trial's last sample {n}"
            )));
        }
        let (q, qd, qdd, tau) = (
            vec_arg(q, "q", dof)?,
            vec_arg(qd, "qd", dof)?,
            vec_arg(qdd, "qdd", dof)?,
            vec_arg(tau, "tau", dof)?,
        );
        let r = &self.plan.reference;
        let e: Vec<f64> = (0..dof).map(|j| r.q().get(k, j) - q[j]).collect();
        let uk = self.u.sample(k.min(n - 1));
        self.record
            .push(self.grid().time(k), true, &q, &qd, &qdd, &tau, uk, &e)
            .map_err(lib_err)
    }
    /// Ends the trial at `stop_time` (s) for the reason the last `check`
    /// returned (or "completed"). Returns sup ‖e‖₂ of the trial, rad.
    fn finish(&mut self, stop_time: f64) -> PyResult<f64> {
        let why = self.stop.unwrap_or(StopReason::Completed);
        self.record.finish(stop_time, why).map_err(lib_err)?;
        Ok(self.record.max_error_norm())
    }
    /// Whether the finished trial is accurate: it completed and sup ‖e‖₂ ≤ μ.
    fn accurate(&self) -> bool {
        self.record.reason().is_completed() && self.record.max_error_norm() <= self.mu
    }
    /// The update between trials: the learning law turns the finished
    /// record into the next feedforward; the learning state advances.
    fn update(&mut self, py: Python<'_>) -> PyResult<()> {
        let Self {
            law,
            record,
            plan,
            u0,
            u,
            ws,
            ..
        } = self;
        py.detach(|| law.update(record, &plan.reference, u0, u, ws))
            .map_err(lib_err)?;
        let next = self.state.trial() + 1;
        self.state.set_input(next, &self.u).map_err(lib_err)?;
        self.state.record_trial(
            self.record.stop_time(),
            self.record.reason(),
            self.record.max_error_norm(),
        );
        Ok(())
    }
    /// The learning state as JSON text.
    fn state_json(&self) -> String {
        self.state.to_json()
    }
    /// Saves the learning state to `path` atomically: a new file beside
    /// it, synced, renamed over `path`, folder synced — a crash leaves the
    /// old file or the new one, never half of one.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        write_atomic(&path, self.state.to_json().as_bytes())
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display())))
    }
    /// Loads a learning state saved by `save` (refused when it belongs to
    /// another law, grid or arm); the next trial continues from it.
    fn load(&mut self, path: PathBuf) -> PyResult<()> {
        // The library's capped reader: a path to /dev/zero is refused at
        // the cap instead of growing memory.
        let bytes =
            coilc::persist::read_capped(&path, coilc::persist::MAX_INPUT_BYTES).map_err(|e| {
                pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display()))
            })?;
        let text = String::from_utf8(bytes)
            .map_err(|e| value_err(format!("{}: not UTF-8 text: {e}", path.display())))?;
        let st =
            LState::from_json(&text).map_err(|e| value_err(format!("{}: {e}", path.display())))?;
        st.check_compatible(&self.law, self.grid(), self.plan.dof())
            .map_err(|e| value_err(format!("{}: {e}", path.display())))?;
        self.u = st.input().map_err(lib_err)?;
        self.state = st;
        Ok(())
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    coilc::persist::write_atomic(path, bytes)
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

/// Runs the experiment's `[sweep]` section: every scenario (on `threads`
/// threads, default all cores, GIL released; Ctrl-C ends the sweep after
/// the scenarios in flight and raises `KeyboardInterrupt`). Returns the
/// scenario table: one dict per (scenario, method) with `scenario`,
/// `redraws`, the swept keys (as the CLI's `scenarios.csv` writes them,
/// text), `method`, `first_accurate_trial`, `robot_time_s`, `violations`,
/// `velocity_violations`, `early_stops`, `final_max_error_rad`, `stalled`,
/// `status` — `pandas.DataFrame(rows)` makes it a frame.
#[pyfunction]
#[pyo3(signature = (experiment, threads=None))]
fn sweep<'py>(
    py: Python<'py>,
    experiment: &Experiment,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyList>> {
    let sw = experiment::sweep::Sweep::parse(
        &experiment.src.origin,
        &experiment.src.text,
        &experiment.overrides,
        &experiment.base,
    )
    .map_err(problems)?;
    let n = sw.scenarios;
    let workers = threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, n.max(1));
    let next = AtomicUsize::new(0);
    let cancel = AtomicBool::new(false);
    let slots: Vec<std::sync::Mutex<Option<_>>> =
        (0..n).map(|_| std::sync::Mutex::new(None)).collect();
    let mut interrupt: Option<PyErr> = None;
    py.detach(|| {
        std::thread::scope(|s| {
            let hs: Vec<_> = (0..workers)
                .map(|_| {
                    s.spawn(|| loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= n || cancel.load(Ordering::Relaxed) {
                            break;
                        }
                        let (info, plan) = sw.scenario(i);
                        let r = plan
                            .map(|p| experiment::sweep::run_scenario(&p, &sw.spec.stall, false));
                        if let Ok(mut slot) = slots[i].lock() {
                            *slot = Some((info, r));
                        }
                    })
                })
                .collect();
            while hs.iter().any(|h| !h.is_finished()) {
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
        })
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    let cols = sw.columns();
    let rows = PyList::empty(py);
    for slot in slots {
        let Some((info, r)) = slot.into_inner().ok().flatten() else {
            return Err(CoilcError::new_err(
                "a sweep worker ended early (a bug in coilc; please report it)",
            ));
        };
        let base = |d: &Bound<'py, PyDict>| -> PyResult<()> {
            d.set_item("scenario", info.index)?;
            d.set_item("redraws", info.redraws)?;
            for (c, v) in cols.iter().zip(&info.values) {
                d.set_item(c, v)?;
            }
            Ok(())
        };
        match r {
            Err(p) => {
                let d = PyDict::new(py);
                base(&d)?;
                d.set_item("status", p.to_string())?;
                rows.append(d)?;
            }
            Ok(res) => {
                for m in &res.rows {
                    let d = PyDict::new(py);
                    base(&d)?;
                    d.set_item("method", &m.method)?;
                    d.set_item("first_accurate_trial", m.first_accurate_trial)?;
                    d.set_item("robot_time_s", m.robot_time_s)?;
                    d.set_item("violations", m.violations)?;
                    d.set_item("velocity_violations", m.velocity_violations)?;
                    d.set_item("early_stops", m.early_stops)?;
                    d.set_item("final_max_error_rad", m.final_max_error_rad)?;
                    d.set_item("stalled", m.stalled)?;
                    d.set_item("status", &m.status)?;
                    rows.append(d)?;
                }
            }
        }
    }
    Ok(rows)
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
    m.add_class::<Experiment>()?;
    m.add_class::<RunResult>()?;
    m.add_class::<Learner>()?;
    m.add_class::<Plant>()?;
    m.add_function(wrap_pyfunction!(_bench_rnea_loop, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    Ok(())
}
