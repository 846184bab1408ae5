"""Fast nonlinear model predictive control by Ohtsuka's C/GMRES method.

A model is given as text in the derive's language (expressions may be written in Python's
syntax, so SymPy's output is accepted as it is) or as SymPy expressions, compiled to machine code
at run time; the solvers, closed loops and sweeps run in Rust.

>>> import cgmres
>>> model = cgmres.Model('''
... #[ocp(states(p, v), inputs(a), dynamics(p = "v", v = "a"),
...       stage_cost = "0.5*(q*p**2 + v**2 + a**2)")]
... struct Cart { q: f64 }
... ''', parameters={"q": 1.0})
>>> solver = cgmres.SingleShooting(model, stages=20, horizon={"final_length": 1.0, "rate": 0.0})
>>> solver.init_newton_gmres(0.0, [1.0, 0.0], [0.0]).converged
True
>>> log = cgmres.simulate(solver, 1.0, [1.0, 0.0])
>>> bool(abs(log.x[-1, 0]) < 1.0)
True
"""

from ._cgmres import (
    InitInfo,
    Model,
    ModelError,
    MultipleShooting,
    SettingsError,
    SingleShooting,
    SolverError,
    UpdateInfo,
    default_settings,
    plain_settings,
)
from ._loop import Log, PerformanceWarning, simulate
from ._sweep import Sweep, grid, sweep
from ._sympy import bound, from_sympy, sympy_text

__all__ = [
    "InitInfo",
    "Log",
    "Model",
    "ModelError",
    "MultipleShooting",
    "PerformanceWarning",
    "SettingsError",
    "SingleShooting",
    "SolverError",
    "Sweep",
    "UpdateInfo",
    "bound",
    "default_settings",
    "from_sympy",
    "grid",
    "plain_settings",
    "simulate",
    "sweep",
    "sympy_text",
]
