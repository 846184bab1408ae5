"""The cart-pole and the hexacopter defined from Python reproduce the derived Rust models'
closed loops (the repository's examples, compiled by `#[derive(Ocp)]`) to 1e-10."""

import numpy as np

import cgmres
from models import (
    CARTPOLE,
    CARTPOLE_MULTIPLE,
    CARTPOLE_PARAMETERS,
    CARTPOLE_SINGLE,
    HEXACOPTER,
    HEXACOPTER_MULTIPLE,
    HEXACOPTER_PARAMETERS,
)


def assert_same_loop(log, reference, nx, nu):
    """Every state and input of every sample within 1e-10 (relative above 1)."""
    assert log.ok, log.failure
    assert len(log) == len(reference["t"])
    np.testing.assert_array_equal(log.t, reference["t"])
    x = np.column_stack([reference[f"x{i}"] for i in range(nx)])
    u = np.column_stack([reference[f"u{i}"] for i in range(nu)])
    for got, want in ((log.x, x), (log.u, u)):
        scale = np.maximum(np.abs(want), 1.0)
        assert np.max(np.abs(got - want) / scale) <= 1e-10


def plain(settings):
    return {**cgmres.plain_settings(), **settings}


def test_cartpole_single_and_multiple_shooting_reproduce_the_derived_loops(derived):
    reference = derived("cartpole", 1.0, "--derived")
    model = cgmres.Model(CARTPOLE, parameters=CARTPOLE_PARAMETERS)
    for solver_class, settings, name in (
        (cgmres.SingleShooting, CARTPOLE_SINGLE, "single_shooting"),
        (cgmres.MultipleShooting, CARTPOLE_MULTIPLE, "multiple_shooting"),
    ):
        solver = solver_class(model, plain(settings))
        solver.init_zero_horizon(0.0, np.zeros(4), [0.01])
        log = cgmres.simulate(solver, 1.0, np.zeros(4), plant_substeps=10)
        assert_same_loop(log, reference[name], 4, 1)
        # The swing-up has begun: the loop is not trivially at rest.
        assert np.max(np.abs(log.x[:, 1])) > 0.1


def test_hexacopter_reproduces_the_derived_loop(derived):
    reference = derived("hexacopter", 1.0)["hexacopter"]
    model = cgmres.Model(HEXACOPTER, parameters=HEXACOPTER_PARAMETERS)
    p = HEXACOPTER_PARAMETERS
    hover = p["m"] * p["g"] / 6.0
    solver = cgmres.MultipleShooting(model, plain(HEXACOPTER_MULTIPLE))
    assert solver.init_zero_horizon(0.0, np.zeros(12), [hover] * 6).converged
    log = cgmres.simulate(solver, 1.0, np.zeros(12))
    assert_same_loop(log, reference, 12, 6)
    assert np.max(np.abs(log.x[:, 0])) > 0.1
