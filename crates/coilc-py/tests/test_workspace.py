"""Workspace constraints on the robot side from Python: a COILC learner of
an experiment with a `[[workspace]]` table stops on it (`check` returns
`"workspace:NAME@FRAME"`), `Learner.set_workspace` sets the same tables
(the library call C's `coilc_session_set_workspace` makes), and its
refusals name the problem and change nothing."""

import numpy as np
import pytest

import coilc
from conftest import EXPERIMENTS

BASE = (EXPERIMENTS / "planar-2link.toml").read_text()


def floor(y_min, name="floor", frame="tip"):
    """A floor `y >= y_min` (m; the arm moves in the x-y plane, gravity along -y)."""
    return (
        f'[[workspace]]\nname = "{name}"\nframe = "{frame}"\n'
        f"halfspace = [{{ normal = [0, -1, 0], offset_m = {-y_min!r} }}]\n"
    )


def tip_y(exp, q):
    return exp.model("estimate").forward_kinematics(np.asarray(q))[..., 1, 3]


def desired_floor(exp):
    """5 cm under the desired path's lowest tip point (admissible: more
    than mu * ||R|| = 0.02 * 0.98 m of clearance)."""
    ref = exp.learner("coilc").reference()
    return float(tip_y(exp, ref["q"]).min()) - 0.05


def below_floor(exp, ln, k, y_min):
    """A state at sample k inside the joint box whose tip is under y_min:
    joint 1 lowered from the desired position."""
    q_min, q_max = ln.bounds
    q = ln.reference()["q"][k].copy()
    for dq in np.linspace(0.0, 1.5, 301):
        trial = q.copy()
        trial[0] -= dq
        if trial[0] <= q_min[0]:
            break
        if tip_y(exp, trial) < y_min:
            return trial
    pytest.fail("no state inside the box reaches the floor")


def run_until(ln, exp, y_min, k0):
    """Samples 0..k0-1 on the desired path, then at k0 a state under the floor;
    returns what each check said."""
    ref = ln.reference()
    said = []
    ln.begin_trial()
    for k in range(k0):
        q, qd = ref["q"][k], ref["qd"][k]
        said.append(ln.check(k, q, qd))
        assert said[-1] is None, (k, said[-1])
        ln.push(k, q, qd, None, ln.torque(k, q, qd))
    q = below_floor(exp, ln, k0, y_min)
    assert np.all(q > ln.bounds[0]) and np.all(q < ln.bounds[1])
    said.append(ln.check(k0, q, ref["qd"][k0]))
    return said


def test_an_experiments_workspace_table_stops_the_coilc_learner():
    plain = coilc.Experiment.from_toml_str(BASE)
    y_min = desired_floor(plain)
    exp = coilc.Experiment.from_toml_str(BASE + "\n" + floor(y_min))
    ln = exp.learner("coilc")
    assert ln.workspace == ["floor@tip"]
    said = run_until(ln, exp, y_min, 200)
    assert said[-1] == "workspace:floor@tip"
    # Latched: the push is refused, the next check repeats the stop.
    with pytest.raises(coilc.CoilcError, match="stopped at sample 200"):
        ln.push(200, ln.reference()["q"][200], ln.reference()["qd"][200], None, np.zeros(2))
    ln.finish(200 * ln.h)
    ln.update()
    # The same state without the table does not stop (the joint box holds).
    bare = plain.learner("coilc")
    assert bare.workspace == []
    assert run_until(bare, plain, y_min, 200)[-1] is None


def test_set_workspace_mirrors_c_and_refuses_what_c_refuses():
    exp = coilc.Experiment.from_toml_str(BASE)
    y_min = desired_floor(exp)
    ln = exp.learner("coilc")
    ln.set_workspace(floor(y_min, name="table"))
    assert ln.workspace == ["table@tip"]
    assert run_until(ln, exp, y_min, 150)[-1] == "workspace:table@tip"
    ln.abort_trial()

    with pytest.raises(coilc.CoilcError):
        ln.begin_trial()
        ln.set_workspace(floor(y_min - 1.0))
    ln.abort_trial()
    with pytest.raises(ValueError, match="'tool9'"):
        ln.set_workspace(floor(y_min, frame="tool9"))
    with pytest.raises(ValueError, match="no \\[\\[workspace\\]\\] table"):
        ln.set_workspace("")
    with pytest.raises(ValueError, match="keep"):
        ln.set_workspace(
            '[[workspace]]\nname = "box"\nframe = "tip"\n'
            "box_min_m = [0, 0, 0]\nbox_max_m = [1, 1, 1]\n"
        )
    assert ln.workspace == ["table@tip"], "the refusals changed nothing"
    # Replaces: the experiment's (or an earlier call's) tables go.
    ln.set_workspace(floor(y_min - 1.0, name="deep"))
    assert ln.workspace == ["deep@tip"]
    for method in ("bea", "standard"):
        with pytest.raises(ValueError, match="coilc"):
            exp.learner(method).set_workspace(floor(y_min))
