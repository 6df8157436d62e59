"""MuJoCo as a plant: the MJCF export proven against coilc's own dynamics,
and COILC on the paper experiment driving MuJoCo's integrator and friction.

`mujoco` comes from PyPI (crates/coilc-py-test installs it into the test
venv). Where it cannot be installed these tests are skipped — unless
COILC_REQUIRE_PYTHON=1 (set by .ci/run), which makes that a failure.
"""

import importlib.util
import os

import numpy as np
import pytest

import coilc
from conftest import EXPERIMENTS, ROOT

try:
    import mujoco
except ImportError as e:  # pragma: no cover - depends on the machine
    if os.environ.get("COILC_REQUIRE_PYTHON") == "1":
        raise RuntimeError(f"mujoco is not installed and COILC_REQUIRE_PYTHON=1: {e}") from e
    pytest.skip(f"mujoco is not installed: {e}", allow_module_level=True)

spec = importlib.util.spec_from_file_location(
    "mujoco_plant", ROOT / "examples" / "python" / "mujoco_plant.py")
mujoco_plant = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mujoco_plant)


def paper():
    return coilc.Experiment.from_toml(str(EXPERIMENTS / "paper.toml"))


def random_states(rng, n, m):
    """n states inside MuJoCo's joint ranges (no limit constraint active)."""
    lo, hi = m.jnt_range[:, 0], m.jnt_range[:, 1]
    span = np.where(m.jnt_limited.astype(bool), hi - lo, 2 * np.pi)
    base = np.where(m.jnt_limited.astype(bool), lo, -np.pi)
    q = base + span * rng.uniform(0.05, 0.95, (n, m.nq))
    return q, rng.normal(0, 1.0, (n, m.nv)), rng.normal(0, 3.0, (n, m.nv))


def full_mass_matrix(m, d, out):
    """mj_fullM across MuJoCo versions: (m, d, dst) from 3.3 on, (m, dst, qM)
    before."""
    if hasattr(d, "qM"):
        mujoco.mj_fullM(m, out, d.qM)
    else:
        mujoco.mj_fullM(m, d, out)


def compare(m, arm, n=20, seed=1):
    """MuJoCo's inverse dynamics (mj_inverse) and mass matrix (mj_fullM)
    against coilc's rnea and crba at random states; returns the worst
    relative errors."""
    d = mujoco.MjData(m)
    rng = np.random.default_rng(seed)
    q, qd, qdd = random_states(rng, n, m)
    worst_tau = worst_m = 0.0
    full = np.zeros((m.nv, m.nv))
    for i in range(n):
        d.qpos[:], d.qvel[:], d.qacc[:] = q[i], qd[i], qdd[i]
        mujoco.mj_inverse(m, d)
        assert d.nefc == 0  # no constraint takes part
        tau = arm.rnea(q[i], qd[i], qdd[i])
        worst_tau = max(worst_tau, np.max(np.abs(d.qfrc_inverse - tau)) / np.max(np.abs(tau)))
        full_mass_matrix(m, d, full)
        mm = arm.crba(q[i])
        worst_m = max(worst_m, np.max(np.abs(full - mm)) / np.max(np.abs(mm)))
    return worst_tau, worst_m


def test_paper_arm_export_matches_coilc_inverse_dynamics_and_mass_matrix():
    # The simulated arm, payload as a body, friction off (MuJoCo's dry
    # friction is a constraint, not a function of q̇): armature, masses,
    # inertias, frames and gravity all agree to rounding.
    e = paper()
    m = mujoco.MjModel.from_xml_string(e.mjcf(friction=False))
    assert m.nq == 6 and m.nbody == 8  # world, six links, the payload
    assert m.opt.timestep == e.learner("coilc").h
    worst_tau, worst_m = compare(m, e.model("truth").with_friction(False))
    assert worst_tau < 1e-9 and worst_m < 1e-9, (worst_tau, worst_m)


def test_builtin_and_urdf_arms_export_to_the_same_dynamics():
    # A DH table and a URDF (general joint origins, a turned root frame).
    for arm in [coilc.Model.builtin("puma560").with_friction(False),
                coilc.Model.builtin("puma560-akb").with_friction(False),
                coilc.Model.from_urdf(ROOT / "crates" / "coilc" / "data" / "arms" / "puma560.urdf",
                                      rigid=True)]:
        m = mujoco.MjModel.from_xml_string(arm.to_mjcf(joint_ranges=False))
        worst_tau, worst_m = compare(m, arm)
        assert worst_tau < 1e-9 and worst_m < 1e-9, (arm, worst_tau, worst_m)


def test_motor_data_become_armature_damping_and_frictionloss():
    arm = coilc.Model.builtin("puma560")
    m = mujoco.MjModel.from_xml_string(arm.to_mjcf())
    # Armature: the mass matrix with it minus the one without, on the diagonal.
    d = np.diag(arm.crba(np.zeros(6)) - arm.with_armature(False).crba(np.zeros(6)))
    np.testing.assert_allclose(m.dof_armature, d, rtol=1e-12)
    # coilc's friction torque alone: with friction minus without.
    z = np.zeros(6)
    rigid = arm.with_friction(False)

    def friction(v):
        return arm.rnea(z, np.full(6, v), z) - rigid.rnea(z, np.full(6, v), z)

    # Damping: the slope of coilc's friction far from q̇ = 0 (where the
    # Coulomb term is flat) is G²B; MuJoCo's damping must be that.
    np.testing.assert_allclose(m.dof_damping, friction(3.0) - friction(2.0), rtol=1e-9)
    # Dry friction: half the jump of coilc's Coulomb term across q̇ = 0.
    np.testing.assert_allclose(m.dof_frictionloss, (friction(1e-9) - friction(-1e-9)) / 2,
                               rtol=1e-6)


def test_coilc_on_the_mujoco_plant_reaches_mu_inside_the_box():
    # The learner as the experiment gives it, the paper experiment,
    # MuJoCo's Euler step and dry friction as the plant.
    e = paper()
    r = mujoco_plant.run(e, "coilc", trials=16, log=lambda *_: None)
    assert r["first_accurate"] is not None and r["first_accurate"] <= 15, r
    assert r["robot_time_s"] > 0
    if getattr(e.learner("coilc"), "predictive", False):
        # The predictive stop: no sample of the true MuJoCo state outside.
        assert r["true_outside"] == 0, r
    else:
        # A sample-level stop sees the crossing one sample late: exactly
        # each stopped trial's last sample lies outside, by less than one
        # sample's motion (|q̇|·h ≤ 2 rad/s · 1 ms).
        assert r["true_outside"] == r["early_stops"] > 0, r
        assert 0 < r["worst_true_excess_rad"] < 2e-3, r
