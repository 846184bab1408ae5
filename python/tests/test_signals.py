"""A model's signals from Python: written by a Python function the model is given, NaN (and
refused by the solver) until then, kept by copies and pickles; the same loop as the model that
writes its reference as an expression of t."""

import copy
import math
import pickle
import sys

import numpy as np
import pytest

import cgmres

# A double integrator tracking the reference r(t), a signal.
TRACKER = """
#[ocp(states(p, v), inputs(a), signals(r), signal_fn = reference)]
#[ocp(
    dynamics(p = v, v = a),
    stage_cost = 0.5 * (q * (p - r).powi(2) + v.powi(2) + 0.1 * a.powi(2)),
    terminal_cost = 0.5 * q * (p - r).powi(2),
)]
struct Tracker { q: f64 }
"""

# The same problem, its reference written as an expression of t.
TIMED = """
#[ocp(states(p, v), inputs(a))]
#[ocp(
    let r = (2.0 * t).sin(),
    dynamics(p = v, v = a),
    stage_cost = 0.5 * (q * (p - r).powi(2) + v.powi(2) + 0.1 * a.powi(2)),
    terminal_cost = 0.5 * q * (p - r).powi(2),
)]
struct Timed { q: f64 }
"""

SETTINGS = {"sampling_time": 0.01, "stages": 20, "horizon": {"final_length": 1.0, "rate": 0.0}, "kmax": 10}


def reference(t):
    return [math.sin(2.0 * t)]


def loop(model):
    solver = cgmres.SingleShooting(model, SETTINGS)
    solver.init_newton_gmres(0.0, [0.0, 0.0], [0.0])
    return cgmres.simulate(solver, 2.0, [0.0, 0.0])


def test_signals_are_refused_until_the_model_is_given_them():
    model = cgmres.Model(TRACKER, parameters={"q": 10.0})
    assert model.signals == ["r"]
    solver = cgmres.SingleShooting(model, SETTINGS)
    with pytest.raises(cgmres.SolverError, match="set_signals") as e:
        solver.init_newton_gmres(0.0, [0.0, 0.0], [0.0])
    assert e.value.kind == "NonFiniteSignal"
    with pytest.raises(cgmres.ModelError, match="declares no signals"):
        cgmres.Model(TIMED).set_signals(reference)
    with pytest.raises(TypeError, match="signals"):
        model.set_signals([0.0])


def test_a_signal_function_gives_the_loop_of_the_reference_written_in_t():
    given = cgmres.Model(TRACKER, parameters={"q": 10.0}, signals=reference)
    timed = cgmres.Model(TIMED, parameters={"q": 10.0})
    x, u = [0.4, -0.1], [0.3]
    for t in (0.0, 0.37, 1.5):
        assert given.stage_cost(t, x, u) == pytest.approx(timed.stage_cost(t, x, u), rel=1e-14)
    a, b = loop(given), loop(timed)
    assert a.ok and b.ok
    # Python's sine and the model's differ in the last bit, which the forward differences of
    # the continuation amplify.
    np.testing.assert_allclose(a.x, b.x, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(a.u, b.u, rtol=1e-8, atol=1e-9)
    # The signal is what moves it: with r = 0 the vehicle stays at rest.
    still = loop(cgmres.Model(TRACKER, parameters={"q": 10.0}, signals=lambda t: [0.0]))
    assert np.max(np.abs(a.x[:, 0])) > 0.3 and np.max(np.abs(still.x)) < 1e-12


def test_a_signal_function_that_raises_fails_the_update_and_is_reported(monkeypatch):
    reported = []
    monkeypatch.setattr(sys, "unraisablehook", reported.append)

    source = {"up": True}

    def broken(t):
        if not source["up"]:
            raise RuntimeError("no reference")
        return reference(t)

    model = cgmres.Model(TRACKER, parameters={"q": 10.0}, signals=broken)
    solver = cgmres.SingleShooting(model, SETTINGS)
    solver.init_newton_gmres(0.0, [0.0, 0.0], [0.0])
    source["up"] = False
    with pytest.raises(cgmres.SolverError) as e:
        solver.update(0.0, [0.0, 0.0])
    assert e.value.kind == "NonFiniteSignal"
    assert any("no reference" in str(r.exc_value) for r in reported)
    # Too many values are reported the same way.
    reported.clear()
    model.set_signals(lambda t: [0.0, 1.0])
    with pytest.raises(cgmres.SolverError):
        cgmres.SingleShooting(model, SETTINGS).init_newton_gmres(0.0, [0.0, 0.0], [0.0])
    assert any("returned 2 values" in str(r.exc_value) for r in reported)


def test_copies_pickles_and_the_solvers_model_keep_the_signal_function():
    model = cgmres.Model(TRACKER, parameters={"q": 10.0}, signals=reference)
    solver = cgmres.SingleShooting(model, SETTINGS)
    x, u = [0.4, -0.1], [0.3]
    expected = model.stage_cost(0.37, x, u)
    for twin in (
        model.copy(),
        copy.deepcopy(model),
        pickle.loads(pickle.dumps(model)),
        pickle.loads(pickle.dumps(solver.model)),
    ):
        assert twin.stage_cost(0.37, x, u) == expected
