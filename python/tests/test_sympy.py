"""A model given as SymPy expressions equals the same model given as text."""

import numpy as np
import pytest
import sympy

import cgmres
from models import CARTPOLE, CARTPOLE_PARAMETERS, cartpole_sympy


def test_the_sympy_cartpole_equals_the_text_one_in_every_evaluation():
    from_sympy = cartpole_sympy()
    text = cgmres.Model(CARTPOLE, parameters=CARTPOLE_PARAMETERS)
    assert from_sympy.states == text.states and from_sympy.inputs == text.inputs
    assert from_sympy.dims == text.dims
    rng = np.random.default_rng(3)

    def close(a, b):
        a, b = np.asarray(a), np.asarray(b)
        assert np.all(np.abs(a - b) <= 1e-12 * np.maximum(np.abs(b), 1.0))

    for _ in range(50):
        xv, uv, lmd, t = rng.normal(size=4), rng.normal(size=1) * 5, rng.normal(size=4), rng.uniform()
        close(from_sympy.f(t, xv, uv), text.f(t, xv, uv))
        close(from_sympy.f_x(t, xv, uv), text.f_x(t, xv, uv))
        close(from_sympy.f_u(t, xv, uv), text.f_u(t, xv, uv))
        close(from_sympy.stage_cost(t, xv, uv), text.stage_cost(t, xv, uv))
        close(from_sympy.terminal_cost(t, xv), text.terminal_cost(t, xv))
        for a, b in zip(from_sympy.h_grad(t, xv, uv, lmd), text.h_grad(t, xv, uv, lmd)):
            close(a, b)


def test_the_sympy_text_keeps_every_float_exactly():
    p, v, a = sympy.symbols("p v a")
    third = 1.0 / 3.0
    text = cgmres.sympy_text([p], [a], [sympy.Float(third) * a], a**2 + sympy.E * p**2)
    assert repr(third) in text
    model = cgmres.Model(text)
    assert model.f(0.0, [0.0], [1.0])[0] == third
    assert model.stage_cost(0.0, [1.0], [0.0]) == pytest.approx(np.e, rel=1e-15)


def test_an_undeclared_symbol_is_named():
    p, a, k = sympy.symbols("p a k")
    with pytest.raises(ValueError, match=r"\['k'\] are neither states, inputs nor parameters"):
        cgmres.sympy_text([p], [a], [k * a], a**2)
