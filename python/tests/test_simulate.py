"""`cgmres.simulate`: the closed loop in Rust, its plant a model or a Python function, parameter
events, model mismatch, measurements apart from the plant."""

import math
import warnings

import numpy as np
import pytest

import cgmres
from models import CARTPOLE, CARTPOLE_PARAMETERS, CARTPOLE_SINGLE


@pytest.fixture
def model():
    return cgmres.Model(CARTPOLE, parameters=CARTPOLE_PARAMETERS)


def solver(model):
    s = cgmres.SingleShooting(model, {**cgmres.plain_settings(), **CARTPOLE_SINGLE})
    s.init_zero_horizon(0.0, np.zeros(4), [0.01])
    return s


def same(a, b):
    for k in ("t", "x", "u", "solution_u", "error", "error_after", "gmres_iterations", "step"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert a.failure == b.failure and a.failed_updates == b.failed_updates


def test_a_python_plant_gives_the_model_plants_loop_and_says_it_is_slower(model):
    rust = cgmres.simulate(solver(model), 0.1, np.zeros(4))
    with pytest.warns(cgmres.PerformanceWarning, match="Python's speed"):
        python = cgmres.simulate(solver(model), 0.1, np.zeros(4), plant=model.f)
    same(rust, python)
    assert rust.x.shape == (100, 4) and rust.u.shape == (100, 1) and rust.ok


def test_an_event_changes_the_setpoint_at_its_sample(model):
    goal = [0.5, math.pi, 0.0, 0.0]
    stepped = cgmres.simulate(solver(model), 0.3, np.zeros(4), events=[(0.1, "x_ref", goal)])
    plain = cgmres.simulate(solver(model), 0.3, np.zeros(4))
    k = 100
    np.testing.assert_array_equal(stepped.u[:k], plain.u[:k])
    assert not np.array_equal(stepped.u[k + 1 :], plain.u[k + 1 :])
    with pytest.raises(cgmres.ModelError, match="no parameter `goal`"):
        cgmres.simulate(solver(model), 0.3, np.zeros(4), events=[(0.1, "goal", 1.0)])


def test_plant_parameters_are_a_mismatch_of_the_plant_only(model):
    s = solver(model)
    heavy = cgmres.simulate(s, 0.2, np.zeros(4), plant_parameters={"m_c": 3.0})
    nominal = cgmres.simulate(solver(model), 0.2, np.zeros(4))
    assert not np.array_equal(heavy.x, nominal.x)
    assert s.get("m_c") == 2.0
    other = model.copy()
    other["m_c"] = 3.0
    same(heavy, cgmres.simulate(solver(model), 0.2, np.zeros(4), plant=other))


def test_a_nan_measurement_leaves_the_plant_alone(model):
    def measure(t, x):
        return np.full(4, math.nan) if abs(t - 0.05) < 1e-9 else x

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", cgmres.PerformanceWarning)
        log = cgmres.simulate(solver(model), 0.1, np.zeros(4), measure=measure, on_failure="hold")
    assert log.failed_updates == 1 and log.failure[1] == "NonFiniteState"
    assert np.all(np.isfinite(log.x)) and len(log) == 100 and log.diverged is None
    assert math.isnan(log.error[50]) and math.isfinite(log.error[51])
    # The per-update columns: NaN or zero where the update failed; the plant receives the
    # current input (the default), so the delivered error is the one after recovery or before.
    assert math.isnan(log.delivered[50]) and log.recovery_evaluations[50] == 0
    assert not log.relaxed[50] and not log.moved.any()
    delivered = np.where(np.isnan(log.error_recovered), log.error, log.error_recovered)
    np.testing.assert_array_equal(log.delivered, delivered)
    assert log.state_fraction.shape == (100,) and log.recovery_evaluations.dtype == np.int64
    # Held: the input of the sample before.
    np.testing.assert_array_equal(log.u[50], log.u[49])


def test_an_exception_in_the_plant_is_raised(model):
    def broken(t, x, u):
        raise RuntimeError("plant broke")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", cgmres.PerformanceWarning)
        with pytest.raises(RuntimeError, match="plant broke"):
            cgmres.simulate(solver(model), 0.1, np.zeros(4), plant=broken)


def test_a_plant_of_another_size_is_refused(model):
    other = cgmres.Model(
        '#[ocp(states(p), inputs(a), dynamics(p = "a"), stage_cost = "a**2")]\nstruct S {}'
    )
    with pytest.raises(ValueError, match="the plant has 1 states and 1 inputs"):
        cgmres.simulate(solver(model), 0.1, np.zeros(4), plant=other)
