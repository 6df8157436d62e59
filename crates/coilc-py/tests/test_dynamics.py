"""Dynamics against the reference data the Rust tests use, shapes, errors."""

import json
import re

import numpy as np
import pytest

import coilc
from conftest import FIXTURES, ROOT

TOL = 1e-12


def dev(a, b):
    """max |a - b| / max(1, max |b|); NaN anywhere fails (NaN > TOL is False, so
    the comparison is written as `not (d <= TOL)`)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


def check(d, what):
    assert d <= TOL, f"{what}: deviation {d:e} > {TOL:e}"


def rtb_states(name, variant, model):
    data = json.loads((FIXTURES / name).read_text())
    for s in data["states"]:
        f = s[variant] if variant else s
        q, qd, qdd = (np.array(s[k]) for k in ("q", "qd", "qdd"))
        check(dev(model.rnea(q, qd, qdd), f["tau_rne"]), f"{name} {s['index']} tau")
        check(dev(model.crba(q), f["M"]), f"{name} {s['index']} M")
        check(dev(model.gravity(q), f["g"]), f"{name} {s['index']} g")
        check(dev(model.coriolis(q, qd), f["C_qd"]), f"{name} {s['index']} C_qd")
        check(dev(model.aba(q, qd, np.array(f["tau_test"])), f["qdd_accel"]), f"{name} qdd")
        check(dev(model.forward_kinematics(q), s["fkine"]), f"{name} {s['index']} fkine")
    return data["states"]


def test_puma560_rigid_body_matches_toolbox():
    m = coilc.Model.builtin("puma560").with_friction(False).with_armature(False)
    rtb_states("puma560_rtb.json", "rigid_body", m)


def test_puma560_toolbox_default_matches_toolbox():
    rtb_states("puma560_rtb.json", "toolbox_default", coilc.Model.builtin("puma560"))


def test_puma560_akb_matches_toolbox():
    rtb_states("puma560akb_rtb.json", None, coilc.Model.builtin("puma560-akb"))


def test_ur5_urdf_matches_pinocchio():
    m = coilc.Model.from_urdf(str(FIXTURES / "ur5.urdf"), rigid=True)
    assert m.dof == 6
    data = json.loads((FIXTURES / "ur5_pinocchio.json").read_text())
    for s in data["states"]:
        i, o = s["input"], s["output"]
        q, qd, qdd, tau = (np.array(i[k]) for k in ("q", "qd", "qdd", "tau"))
        check(dev(m.rnea(q, qd, qdd), o["tau"]), "ur5 tau")
        check(dev(m.crba(q), o["mass_matrix"]), "ur5 M")
        check(dev(m.gravity(q), o["gravity"]), "ur5 g")
        check(dev(m.coriolis(q, qd), o["coriolis"]), "ur5 C_qd")
        check(dev(m.aba(q, qd, tau), o["qdd"]), "ur5 qdd")
        check(dev(m.forward_kinematics(q), o["pose"]), "ur5 pose")


def test_batch_equals_one_state_at_a_time_and_out_is_written():
    m = coilc.Model.builtin("puma560")
    rng = np.random.default_rng(1)
    q, qd, qdd = (rng.uniform(-2, 2, (50, 6)) for _ in range(3))
    tau = m.rnea(q, qd, qdd)
    assert tau.shape == (50, 6)
    for k in range(50):
        assert np.array_equal(tau[k], m.rnea(q[k], qd[k], qdd[k]))
    out = np.empty((50, 6))
    assert m.rnea(q, qd, qdd, out=out) is out
    assert np.array_equal(out, tau)
    M = m.crba(q)
    assert M.shape == (50, 6, 6) and np.array_equal(M[7], m.crba(q[7]))
    T = m.forward_kinematics(q)
    assert T.shape == (50, 4, 4) and np.array_equal(T[3], m.forward_kinematics(q[3]))
    # aba inverts rnea (a second algorithm): M q̈ + h = τ.
    np.testing.assert_allclose(m.aba(q, qd, tau), qdd, rtol=0, atol=1e-9)


def test_non_contiguous_inputs_are_copied_not_misread():
    m = coilc.Model.builtin("puma560")
    rng = np.random.default_rng(2)
    big = rng.uniform(-1, 1, (20, 12))
    q = big[:, ::2]  # a strided view
    assert not q.flags["C_CONTIGUOUS"]
    z = np.zeros((20, 6))
    assert np.array_equal(m.rnea(q, z, z), m.rnea(np.ascontiguousarray(q), z, z))
    qt = np.ascontiguousarray(rng.uniform(-1, 1, (6, 20))).T  # a transposed view
    assert np.array_equal(m.gravity(qt), m.gravity(np.ascontiguousarray(qt)))


def test_lists_are_accepted():
    m = coilc.Model.builtin("puma560")
    assert np.array_equal(m.gravity([0.0] * 6), m.gravity(np.zeros(6)))


@pytest.mark.parametrize("arg", ["q", "qd", "qdd"])
def test_errors_name_the_argument(arg):
    m = coilc.Model.builtin("puma560")
    good = {"q": np.zeros(6), "qd": np.zeros(6), "qdd": np.zeros(6)}
    for bad, pattern in [
        (np.zeros(5), r"shape \(6,\) or \(n, 6\)"),
        (np.zeros((2, 3, 6)), r"shape"),
        (np.zeros(6, dtype=np.float32), r"float64.*float32"),
        (np.zeros(6, dtype=np.int64), r"float64.*int64"),
        (np.array([0, 0, np.nan, 0, 0, 0.0]), r"joint 3 is NaN"),
        (np.array([0, 0, 0, 0, np.inf, 0.0]), r"joint 5 is inf"),
        ("abc", r"float64"),
    ]:
        args = dict(good, **{arg: bad})
        with pytest.raises(ValueError, match=f"^{arg}: .*{pattern}"):
            m.rnea(**args)


def test_batch_nan_names_row_and_joint_and_mismatched_batches_are_refused():
    m = coilc.Model.builtin("puma560")
    q = np.zeros((4, 6))
    q[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"^q: row 2, joint 2 is NaN"):
        m.gravity(q)
    with pytest.raises(ValueError, match=r"^qd: shape"):
        m.coriolis(np.zeros((4, 6)), np.zeros((3, 6)))
    with pytest.raises(ValueError, match=r"^qd: shape"):
        m.coriolis(np.zeros((4, 6)), np.zeros(6))


def test_out_errors_name_out():
    m = coilc.Model.builtin("puma560")
    z = np.zeros(6)
    for out, pattern in [
        (np.zeros(5), "shape"),
        (np.zeros(6, dtype=np.float32), "float64"),
        (np.zeros((6, 2))[:, 0], "contiguous"),
        ([0.0] * 6, "float64"),
    ]:
        with pytest.raises(ValueError, match=f"^out: .*{pattern}"):
            m.rnea(z, z, z, out=out)
    ro = np.zeros(6)
    ro.flags.writeable = False
    with pytest.raises(ValueError, match="^out: "):
        m.rnea(z, z, z, out=ro)


def test_model_constructors_refuse_bad_input():
    with pytest.raises(ValueError, match="no built-in arm `nope`"):
        coilc.Model.builtin("nope")
    with pytest.raises(ValueError):
        coilc.Model.from_urdf(str(ROOT / "does-not-exist.urdf"))
    with pytest.raises(ValueError, match="table"):
        coilc.Model.from_table({"name": "x"})


def test_from_table_gravity_has_the_closed_form():
    # Two links in the xy plane (revolute about z), gravity along -y: holding
    # them straight out along x at q = 0 takes g1 = (m1 c1 + m2 (l1 + c2)) g,
    # g2 = m2 c2 g, with the centres of mass c1, c2 from the joints.
    table = {
        "name": "two",
        "convention": "standard",
        "gravity_m_s2": [0.0, -9.81, 0.0],
        "link": [
            {"a_m": 0.6, "mass_kg": 2.0, "com_m": [-0.3, 0.0, 0.0]},
            {"a_m": 0.5, "mass_kg": 1.0, "com_m": [-0.25, 0.0, 0.0]},
        ],
    }
    m = coilc.Model.from_table(table)
    assert m.dof == 2
    g = m.gravity(np.zeros(2))
    np.testing.assert_allclose(g, [9.81 * (2 * 0.3 + 0.85), 9.81 * 0.25], rtol=0, atol=1e-12)


def test_no_garbage_crashes_the_interpreter():
    m = coilc.Model.builtin("puma560")
    junk = [None, 1, "x", [], [[]], np.zeros(0), np.zeros((0, 6)), np.zeros((1, 0)),
            np.zeros(6, dtype=complex), object(), np.array(["a"] * 6), {"a": 1}]
    for j in junk:
        for f in (lambda: m.rnea(j, j, j), lambda: m.crba(j), lambda: m.forward_kinematics(j),
                  lambda: m.aba(np.zeros(6), j, np.zeros(6)), lambda: m.gravity(np.zeros(6), out=j)):
            try:
                f()
            except Exception as e:  # every failure is an ordinary exception
                assert not isinstance(e, (SystemError,)), e
    # an empty batch is a valid batch of zero states
    assert m.rnea(np.zeros((0, 6)), np.zeros((0, 6)), np.zeros((0, 6))).shape == (0, 6)


def test_version_is_the_workspace_version():
    text = (ROOT / "Cargo.toml").read_text()
    ws = re.search(r"\[workspace\.package\][^\[]*?version\s*=\s*\"([^\"]+)\"", text, re.S)
    assert ws and coilc.__version__ == ws.group(1)


def test_fortran_order_out_is_refused():
    m = coilc.Model.builtin("puma560")
    z = np.zeros((6, 6))
    with pytest.raises(ValueError, match="^out: .*contiguous"):
        m.rnea(z, z, z, out=np.zeros((6, 6), order="F"))
