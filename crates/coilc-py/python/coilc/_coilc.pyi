"""Type stubs of the compiled core (coilc._coilc).

Arrays are NumPy float64. A dynamics function takes one state, shape (dof,),
or a batch, shape (n, dof) (the batch loop runs in Rust with the GIL
released); the result has the matching leading dimension. Lists are
converted; another dtype, a wrong shape or a non-finite value raises
ValueError naming the argument. Non-C-contiguous inputs are copied; `out=`
must be C-contiguous, writable float64 of the exact result shape.
Units: SI, rad; joints numbered from 1 in messages.
"""

from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

Array = npt.NDArray[np.float64]
ArrayLike = Union[Array, Sequence[float], Sequence[Sequence[float]]]
Path = Union[str, "PathLike[str]"]

class ExperimentError(Exception):
    """Every problem of an experiment, one per line, as `coilc check` prints them."""

class CoilcError(RuntimeError):
    """The library failed while computing (a diverging simulation, ...)."""

class Data:
    """A workspace of one Model (model.data()); one thread at a time."""

class Model:
    """A rigid-body arm model (immutable: usable from many threads at once)."""

    def data(self) -> Data: ...
    @staticmethod
    def builtin(name: str) -> "Model":
        """A built-in arm: "puma560", "puma560-akb", "puma560-akb-mapped", "planar2r"."""
    @staticmethod
    def from_urdf(path: Path, tip: Optional[str] = None, rigid: bool = False) -> "Model":
        """The chain from the URDF root to `tip` (automatic when None); rigid: no friction."""
    @staticmethod
    def from_table(table: Dict[str, Any]) -> "Model":
        """An arm from the experiment file's `[arm.table]` format (name, convention, link=[...])."""
    def with_friction(self, on: bool) -> "Model": ...
    def with_armature(self, on: bool) -> "Model": ...
    @property
    def name(self) -> str: ...
    @property
    def dof(self) -> int: ...
    def rnea(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, out: Optional[Array] = None, data: Optional["Data"] = None) -> Array:
        """τ = M(q) q̈ + C(q, q̇) q̇ + g(q) + τ_f(q̇), N·m; (dof,) or (n, dof)."""
    def aba(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, out: Optional[Array] = None, data: Optional["Data"] = None) -> Array:
        """q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − g(q) − τ_f(q̇)), rad/s²; (dof,) or (n, dof)."""
    def crba(self, q: ArrayLike, out: Optional[Array] = None, data: Optional["Data"] = None) -> Array:
        """Mass matrix M(q), kg·m²; (dof, dof) or (n, dof, dof)."""
    def gravity(self, q: ArrayLike, out: Optional[Array] = None, data: Optional["Data"] = None) -> Array:
        """g(q), the torque holding the arm still, N·m; (dof,) or (n, dof)."""
    def coriolis(self, q: ArrayLike, qd: ArrayLike, out: Optional[Array] = None, data: Optional["Data"] = None) -> Array:
        """C(q, q̇) q̇ without friction, N·m; (dof,) or (n, dof)."""
    def forward_kinematics(self, q: ArrayLike, out: Optional[Array] = None, data: Optional["Data"] = None) -> Array:
        """Tool pose world ← tool, homogeneous (m); (4, 4) or (n, 4, 4)."""
    def to_mjcf(self, timestep: float = 0.001, integrator: str = "euler",
                joint_ranges: bool = True, torque_limits: bool = True,
                dry_friction: bool = True, visual: bool = True) -> str:
        """The arm as MuJoCo XML (MJCF); timestep in s."""

class Experiment:
    """An experiment (the TOML file) and the folder its relative paths start from."""

    @staticmethod
    def from_toml(path: Path, set: Optional[List[str]] = None) -> "Experiment":
        """Reads a file; `set` holds `key.path=value` overrides as `coilc run --set`."""
    @staticmethod
    def from_toml_str(text: str, base_dir: Optional[Path] = None, set: Optional[List[str]] = None) -> "Experiment": ...
    @staticmethod
    def from_dict(d: Dict[str, Any], base_dir: Optional[Path] = None) -> "Experiment": ...
    @staticmethod
    def example(name: str, dir: Optional[Union[str, PathLike]] = None) -> "Experiment":
        """A built-in example (as `coilc example NAME`); an example with data
        files (ur5-table, csv-trajectory) needs `dir`, where the experiment
        and its files are written and loaded from."""
    @property
    def name(self) -> str: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def to_toml(self) -> str: ...
    def check(self) -> Dict[str, Any]:
        """Raises ExperimentError, or returns name, dof, parts, runs, duration_s, h_s, mu_rad, warnings."""
    def run(self, progress: bool = True, threads: Optional[int] = None) -> "Result":
        """Runs every part and method; Ctrl-C → KeyboardInterrupt after the jobs in flight."""
    def learner(self, method: str = "coilc", part: Optional[str] = None) -> "Learner": ...
    def plant(self) -> "Plant": ...
    def mjcf(self, integrator: str = "euler", joint_ranges: bool = True,
             torque_limits: bool = True, dry_friction: bool = True,
             visual: bool = True, friction: bool = True) -> str: ...
    def model(self, which: str = "truth") -> Model: ...

class Result:
    """What Experiment.run() returns."""

    @property
    def wall_time_s(self) -> float: ...
    def write(self, dir: str, command: Optional[str] = None) -> None:
        """Writes the results folder `coilc run --out DIR` writes (the same bytes but for provenance.json)."""
    def runs(self) -> List[Dict[str, Any]]:
        """part, method, delta_rad, eps_rad, main, delta_study, status, diverged, first_accurate_trial, stayed_accurate, accuracy_lost_at_trial, robot_time_s, total_time_s, kept_trials."""
    def metrics(self, method: str, part: Optional[str] = None, delta: Optional[float] = None) -> Dict[str, Any]:
        """Per-trial arrays: trial, stop_time_s, max_error_rad, min_bound_distance_rad, samples_outside,
        velocity_violations, saturated_samples (n,); max_error_joint_rad, rms_error_joint_rad (n, dof);
        stop_reason (list of str)."""
    def trial(self, method: str, trial: int, part: Optional[str] = None, delta: Optional[float] = None) -> Dict[str, Any]:
        """A kept trial: t (samples,), q, qd, tau, u, e (samples, dof), stop_time_s, stop_reason."""
    def trials_frame(self) -> Any:
        """Every trial of every run as a pandas DataFrame (needs pandas)."""

class Learner:
    """The robot side of one method: stop monitor, trial record, feedback, update, state."""

    @property
    def dof(self) -> int: ...
    @property
    def h(self) -> float: ...
    @property
    def intervals(self) -> int: ...
    @property
    def mu(self) -> float: ...
    @property
    def trial(self) -> int: ...
    @property
    def bounds(self) -> Tuple[Array, Array]: ...
    def set_workspace(self, toml_text: str) -> None:
        """Also stop on the `[[workspace]]` tables in `toml_text` (COILC and braking only)."""
    @property
    def workspace(self) -> List[str]: ...
    @property
    def u(self) -> Array: ...
    def reference(self) -> Dict[str, Array]: ...
    def begin_trial(self) -> None: ...
    def abort_trial(self) -> None: ...
    def check(self, k: int, q: ArrayLike, qd: ArrayLike) -> Optional[str]: ...
    def torque(self, k: int, q: ArrayLike, qd: ArrayLike) -> Array: ...
    def push(self, k: int, q: ArrayLike, qd: ArrayLike, qdd: Optional[ArrayLike], tau: ArrayLike) -> None: ...
    def finish(self, stop_time_s: float) -> float: ...
    predictive: bool
    def accurate(self) -> bool: ...
    def update(self) -> None: ...
    def state_json(self) -> str: ...
    def save(self, path: Path) -> None:
        """Atomic: a new file beside `path`, synced, renamed over it."""
    def load(self, path: Path) -> None: ...

class Plant:
    """The experiment's true arm, stepped one sample at a time (RK4, torque held)."""

    def reset(self, q: ArrayLike, qd: ArrayLike) -> None: ...
    def state(self) -> Tuple[Array, Array]: ...
    def qdd(self) -> Array: ...
    def step(self, tau: ArrayLike) -> Tuple[Array, Array]: ...

def sweep(experiment: Experiment, threads: Optional[int] = None, shard: Optional[Tuple[int, int]] = None,
          out: Optional[str] = None, resume: bool = False) -> List[Dict[str, Any]]:
    """Runs the experiment's [sweep] section on the CLI's runner (shard=(i, n):
    only scenarios with index mod n == i); with out=DIR writes the folder
    `coilc sweep --out DIR` writes (resume=True continues one). One row per
    (scenario, method): scenario, redraws, the swept keys (text, as
    scenarios.csv), method, first_accurate_trial, robot_time_s, violations,
    velocity_violations, early_stops, final_max_error_rad, stalled, status."""

def merge(dirs: List[str], out: str) -> int:
    """Merges every shard folder of one sweep into out (as `coilc merge`);
    returns the number of scenarios."""
