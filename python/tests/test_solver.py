"""The solvers from Python: settings as data, errors as exceptions after which the solver
goes on, what an update reports, parameters changed between updates."""

import math

import numpy as np
import pytest

import cgmres
from models import CARTPOLE, CARTPOLE_PARAMETERS, CARTPOLE_SINGLE


@pytest.fixture
def model():
    return cgmres.Model(CARTPOLE, parameters=CARTPOLE_PARAMETERS)


def started(model, cls=cgmres.SingleShooting, **settings):
    solver = cls(model, {**settings, **CARTPOLE_SINGLE})
    info = solver.init_zero_horizon(0.0, np.zeros(4), [0.01])
    assert info.converged and info.error < 1e-8
    return solver


def test_settings_read_as_serde_names_and_written_back(model):
    solver = cgmres.SingleShooting(model, {"stages": 30}, kmax=7, integrator={"Rk4": {"substeps": 2}})
    s = solver.settings
    assert s["stages"] == 30 and s["kmax"] == 7 and s["integrator"] == {"Rk4": {"substeps": 2}}
    assert s["sampling_time"] == cgmres.default_settings()["sampling_time"]
    # The written settings read back to the same solver settings.
    assert cgmres.SingleShooting(model, s).settings == s
    plain = cgmres.plain_settings()
    assert plain["recovery"]["threshold"] == math.inf
    assert cgmres.SingleShooting(model, plain).settings["recovery"]["threshold"] == math.inf


def test_wrong_settings_raise_settings_error(model):
    with pytest.raises(cgmres.SettingsError, match="unknown field `kmx`"):
        cgmres.SingleShooting(model, kmx=5)
    with pytest.raises(cgmres.SettingsError, match="stages"):
        cgmres.SingleShooting(model, stages=0)
    with pytest.raises(cgmres.SettingsError):
        cgmres.MultipleShooting(model, sampling_time="fast")


def test_a_nan_measurement_raises_and_the_next_update_succeeds(model):
    for cls in (cgmres.SingleShooting, cgmres.MultipleShooting):
        solver = started(model, cls)
        x = np.zeros(4)
        solver.update(0.0, x)
        before = solver.solution.copy()
        with pytest.raises(cgmres.SolverError) as e:
            solver.update(1e-3, [0.0, math.nan, 0.0, 0.0])
        assert e.value.kind == "NonFiniteState"
        np.testing.assert_array_equal(solver.solution, before)
        info = solver.update(1e-3, x)
        assert math.isfinite(info.error_before) and info.gmres_iterations > 0
        with pytest.raises(cgmres.SolverError, match="4"):
            solver.update(2e-3, [0.0, 0.0])


def test_an_update_reports_what_it_did(model):
    solver = started(model, **cgmres.plain_settings())
    info = solver.update(0.0, np.zeros(4))
    assert info.gmres_iterations == 10
    assert info.error_after is not None and info.error_after >= 0.0
    assert info.step == 1.0 and info.recovery_evaluations == 0 and info.elapsed > 0.0
    assert "UpdateInfo(" in repr(info)
    assert solver.input.shape == (1,) and solver.projected_input().shape == (1,)
    rollout = solver.rollout(1e-3, np.zeros(4))
    assert rollout.shape == (101, 4)
    np.testing.assert_array_equal(rollout[0], np.zeros(4))
    assert solver.integrator == "Euler"
    # One optimality measure for both solvers: the same inputs read the same.
    multiple = cgmres.MultipleShooting(model, {**CARTPOLE_SINGLE})
    multiple.init_with_solution(0.0, solver.solution)
    a = multiple.stationarity(1e-3, np.zeros(4))
    b = solver.stationarity(1e-3, np.zeros(4))
    assert abs(a - b) <= 1e-12 * b


def test_a_parameter_set_between_updates_is_taken_up(model):
    solver = started(model)
    x = np.zeros(4)
    for k in range(5):
        solver.update(k * 1e-3, x)
    solver.set("x_ref", [1.0, math.pi, 0.0, 0.0])
    np.testing.assert_array_equal(solver.get("x_ref"), [1.0, math.pi, 0.0, 0.0])
    assert solver.model["x_ref"][0] == 1.0
    info = solver.update(5e-3, x)
    # The solver follows the new setpoint as a path: this update works part of the way there.
    assert info.parameter_fraction is not None


def test_a_python_update_is_a_rust_update(model):
    """The same updates from Python and in Rust's own closed loop give the same inputs."""
    a, b = started(model), started(model)
    log = cgmres.simulate(b, 0.05, np.zeros(4), plant_substeps=10)
    x = np.zeros(4)
    for k in range(len(log)):
        np.testing.assert_array_equal(x, log.x[k])
        a.update(k * 1e-3, x)
        u = a.applied_input()
        np.testing.assert_array_equal(u, log.u[k])
        dt = 1e-3 / 10
        for j in range(10):
            x = rk4(model, k * 1e-3 + j * dt, dt, x, u)


def rk4(model, t, h, x, u):
    k1 = model.f(t, x, u)
    k2 = model.f(t + h / 2, x + h / 2 * k1, u)
    k3 = model.f(t + h / 2, x + h / 2 * k2, u)
    k4 = model.f(t + h, x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
