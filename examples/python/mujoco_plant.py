"""COILC driving a MuJoCo arm: a plant nobody here wrote.

The experiment's simulated arm (its true model, payload included) is
exported to MuJoCo with `Experiment.mjcf()` — coilc's own joint frames,
masses and full inertias; armature, viscous damping and dry friction from
the motor data; the payload as a body; time step = the experiment's h —
and stepped by MuJoCo's own integrator and friction model, one sample at a
time, while the Python `Learner` runs the robot side: per sample check →
torque → step MuJoCo for h → push, a learning update between trials, the
arm reset to the start state before each trial.

Options: measurement noise on q and q̇ (what the learner sees; the box is
judged on the *true* MuJoCo state), an initial-state error, the method
(`coilc`, `bea`, `standard`). Reports, per method: the first accurate trial
(0-based), robot time (the sum of trial durations up to it), early stops,
and how many samples lay outside the box — measured and true.

Run: python examples/python/mujoco_plant.py [experiment.toml]
       [--method coilc,bea] [--trials 30] [--noise 1e-4] [--noise-qd 0]
       [--q0-error 0] [--seed 0] [--predictive on|off]
Needs `pip install mujoco`. Exits 0 when every method reached μ without a
true sample outside the box, 1 otherwise.
"""

import argparse
import pathlib
import sys
import time

import numpy as np

import coilc

HERE = pathlib.Path(__file__).resolve().parent
DEFAULT = HERE.parents[1] / "crates" / "coilc" / "experiments" / "paper.toml"


def load_experiment(path):
    """A file path, or the name of a built-in example."""
    p = pathlib.Path(path)
    if p.exists():
        return coilc.Experiment.from_toml(str(p))
    return coilc.Experiment.example(str(path))


def make_learner(exp, method, predictive=None):
    """The robot-side learner as the experiment gives it; `predictive`
    (True/False) turns the predictive stop on or off where the Learner has
    it (None: as it comes)."""
    learner = exp.learner(method)
    if predictive is not None:
        if not hasattr(learner, "predictive"):
            raise SystemExit("--predictive: this coilc's Learner has no predictive stop")
        learner.predictive = predictive
    return learner


def run(exp, method="coilc", trials=30, noise=0.0, noise_qd=0.0, q0_error=0.0,
        seed=0, predictive=None, log=print):
    """Runs up to `trials` trials of `method` on the MuJoCo plant; returns a
    dict: first_accurate (or None), robot_time_s (or None), trials_run,
    early_stops, measured_outside, true_outside (samples), worst_true_excess_rad
    (how far the true state got past the box, 0 inside), wall_s."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(exp.mjcf())
    d = mujoco.MjData(m)
    learner = make_learner(exp, method, predictive)
    ref = learner.reference()
    q0, qd0 = ref["q"][0], ref["qd"][0]
    lo, hi = learner.bounds
    n, h, dof = learner.intervals, learner.h, learner.dof
    rng = np.random.default_rng(seed)
    out = dict(method=method, first_accurate=None, robot_time_s=None, trials_run=0,
               early_stops=0, measured_outside=0, true_outside=0,
               worst_true_excess_rad=0.0)
    robot_time = 0.0
    t0 = time.perf_counter()
    for trial in range(trials):
        learner.begin_trial()
        mujoco.mj_resetData(m, d)
        d.qpos[:] = q0 + rng.uniform(-q0_error, q0_error, dof) if q0_error else q0
        d.qvel[:] = qd0
        mujoco.mj_forward(m, d)
        # The trial's noise drawn at once: the per-sample loop stays small.
        eq = rng.normal(0.0, noise, (n + 1, dof)) if noise else np.zeros((n + 1, dof))
        ev = rng.normal(0.0, noise_qd, (n + 1, dof)) if noise_qd else np.zeros((n + 1, dof))
        true_q = np.empty((n + 1, dof))
        meas_q = np.empty((n + 1, dof))
        stop, last = n, n
        for k in range(n + 1):
            true_q[k] = d.qpos                       # what the arm does
            q = d.qpos + eq[k]                       # what the sensors say
            qd = d.qvel + ev[k]
            meas_q[k] = q
            if learner.check(k, q, qd) is not None:  # the stop monitor
                stop, last = k, k
                break
            tau = learner.torque(k, q, qd)           # feedback + feedforward
            d.ctrl[:] = tau
            if k < n:
                mujoco.mj_step(m, d)                 # MuJoCo moves the arm for h
            else:
                mujoco.mj_forward(m, d)              # q̈ at the last sample
            # q̈ at the step's start and the torque MuJoCo applied (its
            # motors clamp ctrl to the torque limits).
            learner.push(k, q, qd, d.qacc, d.actuator_force)
        err = learner.finish(stop * h)
        seen_t, seen_m = true_q[: last + 1], meas_q[: last + 1]
        out["true_outside"] += int(np.sum(np.any((seen_t < lo) | (seen_t > hi), axis=1)))
        out["measured_outside"] += int(np.sum(np.any((seen_m < lo) | (seen_m > hi), axis=1)))
        excess = np.maximum(np.max(seen_t - hi), np.max(lo - seen_t))
        out["worst_true_excess_rad"] = max(out["worst_true_excess_rad"], float(excess))
        out["early_stops"] += int(stop < n)
        out["trials_run"] = trial + 1
        robot_time += stop * h
        accurate = learner.accurate()
        log(f"{method} trial {trial}: S = {stop * h:.3f} s, max |e| = {err:.4f} rad"
            + (" (accurate)" if accurate else ""))
        if accurate:
            out["first_accurate"] = trial
            out["robot_time_s"] = robot_time
            break
        learner.update()
    out["wall_s"] = time.perf_counter() - t0
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("experiment", nargs="?", default=str(DEFAULT),
                    help="experiment file or built-in example name")
    ap.add_argument("--method", default="coilc", help="comma-separated: coilc, bea, standard")
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--noise", type=float, default=0.0, help="σ of q measurement noise, rad")
    ap.add_argument("--noise-qd", type=float, default=0.0, help="σ of q̇ noise, rad/s")
    ap.add_argument("--q0-error", type=float, default=0.0,
                    help="initial q uniform in ±this around the start, rad")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--predictive", choices=["on", "off"], default=None,
                    help="predictive stop on/off (default: as the learner comes)")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()
    exp = load_experiment(a.experiment)
    predictive = None if a.predictive is None else a.predictive == "on"
    ok = True
    rows = []
    for method in a.method.split(","):
        r = run(exp, method, a.trials, a.noise, a.noise_qd, a.q0_error, a.seed, predictive,
                log=(lambda *_: None) if a.quiet else print)
        rows.append(r)
        ok &= r["first_accurate"] is not None and r["true_outside"] == 0
    print("method  first_accurate  robot_time_s  early_stops  measured_outside  true_outside"
          "  worst_true_excess_rad  wall_s")
    for r in rows:
        rt = "-" if r["robot_time_s"] is None else f"{r['robot_time_s']:.3f}"
        print(f"{r['method']:<7} {str(r['first_accurate']):>14}  {rt:>12}  {r['early_stops']:>11}"
              f"  {r['measured_outside']:>16}  {r['true_outside']:>12}"
              f"  {r['worst_true_excess_rad']:>21.3e}  {r['wall_s']:>6.1f}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
