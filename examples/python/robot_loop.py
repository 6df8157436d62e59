"""COILC on a robot driven sample by sample from Python.

The shape of an rclpy-style driver (one callback per sample): read (q, q̇),
ask the stop monitor, compute the torque (computed-torque feedback on the
controller's estimate plus the learned feedforward), apply it, record the
sample; between trials, the learning update and an atomic save of the
learning state. `Learner` is the library's robot session: a push needs a
check of its sample, the first stop is latched, and COILC stops one sample
ahead (the predictive stop), so no measured sample lies outside the box
(`--no-predictive` turns that off, to compare). The "robot" is coilc's simulated arm of the experiment
(`Experiment.plant()`: the true model, RK4, torque held over a sample),
stepped one sample at a time.

Run: python examples/python/robot_loop.py [experiment.toml] [--trials N]
Prints one line per trial; exits 0 when a trial reaches the accuracy μ
without leaving the constraint box, 1 otherwise.
"""

import argparse
import os
import pathlib
import sys
import tempfile

import numpy as np

import coilc

HERE = pathlib.Path(__file__).resolve().parent
DEFAULT = HERE.parents[1] / "crates" / "coilc" / "experiments" / "paper.toml"


def run(path, trials, state_file, log=print, predictive=True):
    """Runs up to `trials` trials of COILC; returns (first accurate trial or
    None, whether every measured sample stayed inside the box)."""
    exp = coilc.Experiment.from_toml(str(path))
    learner = exp.learner("coilc")
    learner.predictive = predictive
    robot = exp.plant()
    ref = learner.reference()
    q_min, q_max = learner.bounds
    inside = True
    for trial in range(trials):
        learner.begin_trial()
        robot.reset(ref["q"][0], ref["qd"][0])
        stop = learner.intervals * learner.h
        for k in range(learner.intervals + 1):
            q, qd = robot.state()                   # 1. read the joints
            inside &= bool(np.all(q >= q_min) and np.all(q <= q_max))
            if learner.check(k, q, qd) is not None:  # 2. the stop monitor
                stop = k * learner.h
                break
            tau = learner.torque(k, q, qd)           # 3. feedback + feedforward
            if k < learner.intervals:
                robot.step(tau)                      # 4. the arm moves one sample
            learner.push(k, q, qd, robot.qdd(), tau)  # 5. record it
        err = learner.finish(stop)
        accurate = learner.accurate()
        log(f"trial {trial}: S = {stop:.3f} s, max |e| = {err:.4f} rad"
            + (" (accurate)" if accurate else ""))
        if accurate:
            return trial, inside
        learner.update()                             # between trials
        learner.save(state_file)                     # atomic: old file or new one
        if trial == 3:                               # a restart from the file alone
            learner = exp.learner("coilc")
            learner.predictive = predictive
            learner.load(state_file)
            assert learner.trial == trial + 1
            log(f"restarted from {state_file} at trial {learner.trial}")
    return None, inside


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("experiment", nargs="?", default=str(DEFAULT))
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--no-predictive", action="store_true",
                    help="stop at the measured crossing (a sample outside the box)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        first, inside = run(a.experiment, a.trials, os.path.join(d, "state.json"),
                            predictive=not a.no_predictive)
    print(f"first accurate trial: {first}; stayed inside the box: {inside}")
    return 0 if first is not None and inside else 1


if __name__ == "__main__":
    sys.exit(main())
