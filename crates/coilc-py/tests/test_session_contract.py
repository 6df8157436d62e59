"""The robot-side contract of `Learner` (a wrapper of the library's
`coilc::robot::Session`): one test per defect of the old Python learner
(issue 14's list), a seeded random call-sequence loop, and the `Model`
used from many threads and with huge zero-stride views."""

import json
import random
import threading

import numpy as np
import pytest

import coilc
from conftest import EXPERIMENTS

PAPER = str(EXPERIMENTS / "paper.toml")


def learner(method="coilc", set=None):
    return coilc.Experiment.from_toml(PAPER, set=set).learner(method)


def run_samples(ln, last, dv=lambda k: 0.0):
    """Checks and pushes samples 0..last at q = q_d, qd = qd_d + dv(k);
    returns the stop sample or None."""
    ref = ln.reference()
    z = np.zeros(ln.dof)
    for k in range(last + 1):
        q, qd = ref["q"][k], ref["qd"][k] + dv(k)
        if ln.check(k, q, qd) is not None:
            return k
        ln.push(k, q, qd, z, ln.torque(k, q, qd))
    return None


@pytest.mark.parametrize("method", ["standard", "bea", "coilc"])
def test_a_non_finite_state_stops_every_rule(method):
    # Defect: a NaN velocity did not stop BEA or COILC without velocity bounds.
    ln = learner(method)
    ref = ln.reference()
    for bad in (np.nan, np.inf):
        ln.begin_trial()
        qd = ref["qd"][0].copy()
        qd[1] = bad
        assert ln.check(0, ref["q"][0], qd) == "non_finite:2"
        with pytest.raises(Exception, match="stopped at sample 0"):
            ln.push(0, ref["q"][0], ref["qd"][0], None, np.zeros(6))
        ln.abort_trial()


def test_push_needs_a_check_and_a_stop_is_latched():
    # Defects: pushes without a check were accepted; a stop was not latched.
    ln = learner()
    ref = ln.reference()
    q_min, q_max = ln.bounds
    ln.begin_trial()
    with pytest.raises(coilc.CoilcError, match="not checked"):
        ln.push(0, ref["q"][0], ref["qd"][0], None, np.zeros(6))
    assert ln.check(0, ref["q"][0], ref["qd"][0]) is None
    ln.push(0, ref["q"][0], ref["qd"][0], None, np.zeros(6))
    out = ref["q"][1].copy()
    out[4] = q_max[4] + 0.01
    assert ln.check(1, out, ref["qd"][1]) == "position_max:5"
    # latched: an in-box check repeats the stop; pushes are refused
    assert ln.check(1, ref["q"][1], ref["qd"][1]) == "position_max:5"
    with pytest.raises(coilc.CoilcError, match="stopped at sample 1"):
        ln.push(1, ref["q"][1], ref["qd"][1], None, np.zeros(6))
    with pytest.raises(coilc.CoilcError, match="ends at sample 1"):
        ln.finish(0.5)  # not the stop's time
    err = ln.finish(1 * ln.h)
    assert err == pytest.approx(0.0, abs=1e-12)  # only sample 0 (q = q_d) was learned
    assert not ln.accurate()


def test_cut_short_trials_are_not_accurate_and_update_needs_finish_once():
    # Defects: 10 of 3,401 samples counted as accurate; update without
    # finish was "completed at 0 s"; a second update learned it twice.
    ln = learner("standard")
    ln.begin_trial()
    assert run_samples(ln, 9) is None
    with pytest.raises(coilc.CoilcError, match="not finished"):
        ln.update()
    assert ln.finish(9 * ln.h) == pytest.approx(0.0, abs=1e-12)
    assert not ln.accurate(), "zero error but cut short"
    ln.update()
    assert ln.trial == 1
    with pytest.raises(coilc.CoilcError, match="already learned"):
        ln.update()
    assert ln.trial == 1
    state = json.loads(ln.state_json())["state"]
    assert state["history"][0]["stop_reason"] == "ended_by_driver"
    assert state["history"][0]["stop_time_s"] == pytest.approx(9 * ln.h)


def test_a_full_trial_with_drifting_time_is_accurate():
    ln = learner("standard")
    ln.begin_trial()
    assert run_samples(ln, ln.intervals) is None
    t = 0.0
    for _ in range(ln.intervals):
        t += ln.h  # a driver's clock, with its rounding drift
    assert ln.finish(t) == pytest.approx(0.0, abs=1e-12)
    assert ln.accurate()


def test_a_failed_update_keeps_the_old_input():
    # Defect: a failed update left 1,215 rows of u changed (C rolled back).
    # Gd = 1e306·Kd: a tiny velocity error early changes rows 0…998, a
    # large one from sample 1000 on overflows M̂·s there, mid-update.
    ln = learner("standard", set=["law.gd_over_kd=1e306"])
    ln.begin_trial()
    stop = run_samples(ln, ln.intervals, dv=lambda k: 1e-290 if k < 1000 else 5.0)
    assert stop is None
    ln.finish(ln.intervals * ln.h)
    before = ln.u.copy()
    with pytest.raises(Exception, match="finite|overflow|clamp"):
        ln.update()
    assert np.array_equal(ln.u, before), "rows changed by a failed update"
    assert ln.trial == 0
    assert np.all(np.isfinite(ln.u))


def test_load_checks_rule_trajectory_and_trial_index(tmp_path):
    # Defect: a state of another stop rule loaded; trial 2^64 - 1 accepted.
    a = learner("coilc")
    a.begin_trial()
    run_samples(a, 20)
    a.finish(20 * a.h)
    a.update()
    p = tmp_path / "s.json"
    a.save(str(p))
    with pytest.raises(ValueError, match="stop rule"):
        learner("bea").load(str(p))
    text = p.read_text()
    for bad in ('"trial":18446744073709551615', '"trial":3'):
        q = tmp_path / "bad.json"
        q.write_text(text.replace('"trial":1', bad, 1))
        b = learner("coilc")
        with pytest.raises(ValueError, match="trial index"):
            b.load(str(q))
        assert b.trial == 0
    b = learner("coilc")
    b.load(str(p))
    assert b.trial == 1 and np.array_equal(b.u, a.u)


def test_seeded_random_call_sequences_keep_the_contract(tmp_path):
    """Random begin/check/torque/push/finish/update/save/load sequences never
    crash the interpreter, never record an unchecked or post-stop sample, and
    end in the state a replay of the accepted calls gives."""
    rng = random.Random(14)
    exp = coilc.Experiment.from_toml(PAPER, set=["simulation.h_s=0.01"])
    ref = exp.learner("coilc").reference()
    q_max = exp.learner("coilc").bounds[1]
    n = len(ref["t"]) - 1

    def do(ln, call, path):
        kind, k, out = call
        q = ref["q"][min(k, n)].copy()
        if out:
            q[4] = q_max[4] + 0.01
        qd = ref["qd"][min(k, n)]
        try:
            if kind == "begin":
                ln.begin_trial()
            elif kind == "check":
                return ("ok", ln.check(k, q, qd))
            elif kind == "push":
                ln.push(k, ref["q"][min(k, n)], qd, None, np.zeros(6))
            elif kind == "finish":
                ln.finish(k * ln.h)
            elif kind == "update":
                ln.update()
            elif kind == "save":
                ln.save(path)
            elif kind == "load":
                ln.load(path)
            return ("ok", None)
        except (ValueError, OSError, coilc.CoilcError) as e:
            return ("err", str(e))

    for case in range(25):
        ln = exp.learner("coilc")
        path = str(tmp_path / f"state-{case}.json")
        accepted = []
        checked, latched = None, False
        for _ in range(60):
            kind = rng.choice(["begin", "check", "check", "push", "push", "finish", "update", "save", "load"])
            call = (kind, rng.randrange(0, 8), rng.random() < 0.15)
            status, val = do(ln, call, path)
            if status != "ok":
                continue
            if kind == "begin":
                checked, latched = None, False
            elif kind == "check":
                if val is not None:
                    latched, checked = True, None
                elif not latched:
                    checked = call[1]
            elif kind == "push":
                assert not latched, "a push after a stop was accepted"
                assert checked == call[1], "an unchecked push was accepted"
                checked = None
            accepted.append(call)
        replay = exp.learner("coilc")
        for call in accepted:
            assert do(replay, call, path)[0] == "ok", call
        assert replay.trial == ln.trial
        assert np.array_equal(replay.u, ln.u)


def test_a_model_is_usable_from_many_threads():
    # Defect: 4 threads on one Model raised "Already borrowed" in 7 of 8 calls.
    arm = coilc.Model.builtin("puma560")
    rng = np.random.default_rng(3)
    Q = rng.uniform(-1, 1, (200, 6))
    want = [arm.rnea(q, 0 * q, q) for q in Q]
    errors = []

    def work():
        try:
            for i, q in enumerate(Q):
                assert np.array_equal(arm.rnea(q, 0 * q, q), want[i])
            assert np.array_equal(arm.rnea(Q, 0 * Q, Q), np.array(want))
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(repr(e))

    ts = [threading.Thread(target=work) for _ in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert errors == []
    # A workspace per thread, Pinocchio style; another model's is refused.
    d = arm.data()
    assert np.array_equal(arm.rnea(Q[0], 0 * Q[0], Q[0], data=d), want[0])
    other = coilc.Model.builtin("puma560-akb")
    with pytest.raises(ValueError, match="another Model"):
        other.rnea(Q[0], 0 * Q[0], Q[0], data=d)


def test_a_huge_zero_stride_view_is_refused_before_any_copy():
    arm = coilc.Model.builtin("puma560")
    big = np.lib.stride_tricks.as_strided(np.zeros(6), shape=(10**9, 6), strides=(0, 8))
    with pytest.raises(MemoryError, match="q: a batch of 1000000000"):
        arm.rnea(big, big, big)
