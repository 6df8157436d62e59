"""The robot-side example: COILC from Python, sample by sample, reaches μ
and never leaves the constraint box; the learning state saves and loads."""

import importlib.util
import json

import numpy as np
import pytest

import coilc
from conftest import EXPERIMENTS, ROOT

spec = importlib.util.spec_from_file_location("robot_loop", ROOT / "examples" / "python" / "robot_loop.py")
robot_loop = importlib.util.module_from_spec(spec)
spec.loader.exec_module(robot_loop)


def test_example_reaches_mu_inside_the_box(tmp_path):
    lines = []
    first, inside = robot_loop.run(EXPERIMENTS / "paper.toml", 30, str(tmp_path / "s.json"), lines.append)
    assert first is not None, lines
    assert inside, lines
    assert any("restarted" in l for l in lines)
    # the saved state is the learner's, with one history entry per update
    state = json.loads((tmp_path / "s.json").read_text())
    assert state["format"] == "coilc-session-state"
    assert state["state"]["trial"] == first
    assert len(state["state"]["history"]) == first


def test_monitor_stops_outside_the_box_and_record_refuses_bad_rows(tmp_path):
    e = coilc.Experiment.from_toml(str(EXPERIMENTS / "paper.toml"))
    ln = e.learner("coilc")
    ref = ln.reference()
    q_min, q_max = ln.bounds
    ln.begin_trial()
    assert ln.check(0, ref["q"][0], ref["qd"][0]) is None
    ln.push(0, ref["q"][0], ref["qd"][0], np.zeros(6), np.zeros(6))
    out = ref["q"][0].copy()
    out[4] = q_max[4] + 0.01
    assert ln.check(1, out, ref["qd"][1]) == "position_max:5"
    with pytest.raises(ValueError, match="^qd: "):
        ln.check(0, ref["q"][0], np.zeros(5))
    with pytest.raises(ValueError, match="^q: joint 2 is NaN"):
        ln.torque(0, np.array([0, np.nan, 0, 0, 0, 0.0]), np.zeros(6))
    with pytest.raises(ValueError, match="^k: "):
        ln.push(10**9, ref["q"][0], ref["qd"][0], np.zeros(6), np.zeros(6))


def test_state_load_refuses_another_law(tmp_path):
    a = coilc.Experiment.from_toml(str(EXPERIMENTS / "paper.toml")).learner("coilc")
    p = tmp_path / "s.json"
    a.save(str(p))
    b = coilc.Experiment.from_toml(str(EXPERIMENTS / "planar-2link.toml")).learner("coilc")
    with pytest.raises(ValueError, match="s.json"):
        b.load(str(p))
    a.load(str(p))  # its own state loads
    assert a.trial == 0
