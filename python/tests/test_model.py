"""Run-time models from Python: errors a user can act on, parameters by name, both backends,
copies and pickling, evaluations against finite differences."""

import copy
import pickle

import numpy as np
import pytest

import cgmres
from models import CARTPOLE, CARTPOLE_PARAMETERS


def cartpole(backend="jit"):
    return cgmres.Model(CARTPOLE, backend=backend, parameters=CARTPOLE_PARAMETERS)


def test_a_mistake_raises_model_error_with_a_caret_under_it():
    text = "#[ocp(states(p), inputs(a),\n      dynamics(p = vel + a), stage_cost = a * a)]\nstruct S {}"
    with pytest.raises(cgmres.ModelError) as e:
        cgmres.Model(text)
    message = str(e.value)
    assert message.startswith("2:19: unknown symbol `vel`")
    lines = message.splitlines()
    caret = next(line for line in lines if line.strip().startswith("|") and "^" in line)
    source = next(line for line in lines if "dynamics(p = vel" in line)
    # The caret sits under the `v` of `vel`.
    assert source.index("vel") == caret.index("^")
    assert e.value.diagnostics[0][:2] == (2, 19)
    assert isinstance(e.value, ValueError)


def test_a_mistake_in_python_syntax_is_placed_in_the_string():
    text = '#[ocp(states(p), inputs(a), dynamics(p = "a +* 2"), stage_cost = "a**2")]\nstruct S {}'
    with pytest.raises(cgmres.ModelError, match="1:"):
        cgmres.Model(text)


def test_parameters_by_name():
    model = cgmres.Model(CARTPOLE)
    assert model.parameters[:4] == ["m_c", "m_p", "l", "g"]
    assert np.isnan(model["m_c"])
    model["m_c"] = 2.5
    assert model.get("m_c") == 2.5
    model.set("q", [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(model["q"], [1.0, 2.0, 3.0, 4.0])
    with pytest.raises(cgmres.ModelError, match="no parameter `mass`"):
        model.set("mass", 1.0)
    with pytest.raises(cgmres.ModelError, match="has 4 values, given 1"):
        model.set("q", 1.0)
    values = cartpole().parameter_values()
    assert values["l"] == 0.5 and list(values["x_ref"]) == CARTPOLE_PARAMETERS["x_ref"]


def test_an_unset_parameter_is_refused_by_the_solver_with_what_to_do():
    with pytest.raises(cgmres.SolverError, match=r'model.set\("m_c", value\)') as e:
        cgmres.SingleShooting(cgmres.Model(CARTPOLE))
    assert e.value.kind == "NonFiniteParameter"


def test_names_and_sizes():
    model = cartpole()
    assert model.name == "CartPole"
    assert model.states == ["y", "th", "dy", "dth"]
    assert model.inputs == ["force"]
    assert model.dims["nx"] == 4 and model.dims["nu"] == 1 and model.dims["ni"] == 1
    assert model.backend == "jit"
    assert cartpole("interpreter").backend == "interpreter"


def test_the_jit_and_the_interpreter_agree_bit_for_bit():
    jit, interpreted = cartpole("jit"), cartpole("interpreter")
    rng = np.random.default_rng(1)
    for _ in range(20):
        x, u, lmd = rng.normal(size=4), rng.normal(size=1), rng.normal(size=4)
        t = rng.uniform()
        np.testing.assert_array_equal(jit.f(t, x, u), interpreted.f(t, x, u))
        for a, b in zip(jit.h_grad(t, x, u, lmd), interpreted.h_grad(t, x, u, lmd)):
            np.testing.assert_array_equal(a, b)


def test_jacobians_and_gradients_match_central_differences():
    model = cartpole()
    rng = np.random.default_rng(2)
    x, u, lmd, t = rng.normal(size=4), rng.normal(size=1), rng.normal(size=4), 0.3
    h = 1e-6

    def fd(fun, z):
        cols = []
        for k in range(len(z)):
            e = np.zeros(len(z))
            e[k] = h
            cols.append((np.asarray(fun(z + e)) - np.asarray(fun(z - e))) / (2 * h))
        return np.array(cols).T

    np.testing.assert_allclose(model.f_x(t, x, u), fd(lambda z: model.f(t, z, u), x), rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(model.f_u(t, x, u), fd(lambda z: model.f(t, x, z), u), rtol=1e-6, atol=1e-8)

    def hamiltonian(xx, uu):
        return model.stage_cost(t, xx, uu) + lmd @ model.f(t, xx, uu)

    hx, hu = model.h_grad(t, x, u, lmd)
    np.testing.assert_allclose(hx, fd(lambda z: [hamiltonian(z, u)], x)[0], rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(hu, fd(lambda z: [hamiltonian(x, z)], u)[0], rtol=1e-6, atol=1e-8)


def test_wrong_lengths_raise_value_error():
    model = cartpole()
    with pytest.raises(ValueError, match="x has 3 values, the model has 4"):
        model.f(0.0, [0.0, 0.0, 0.0], [0.0])


def test_copies_and_pickles_keep_text_and_parameters():
    model = cartpole()
    for twin in (model.copy(), copy.deepcopy(model), pickle.loads(pickle.dumps(model))):
        assert twin.text == model.text
        x, u = [0.1, 0.2, 0.3, 0.4], [1.0]
        np.testing.assert_array_equal(twin.f(0.0, x, u), model.f(0.0, x, u))
    twin = model.copy()
    twin["l"] = 1.0
    assert model["l"] == 0.5
    unset = pickle.loads(pickle.dumps(cgmres.Model(CARTPOLE)))
    assert np.isnan(unset["m_c"])


def test_the_package_docstring_example_runs():
    import doctest

    result = doctest.testmod(cgmres)
    assert result.attempted >= 5 and result.failed == 0
