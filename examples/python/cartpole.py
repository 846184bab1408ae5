"""The cart-pole of the reference C/GMRES benchmark as Python math (SymPy), shared by the
examples beside it."""

import math

import sympy as sp

import cgmres

PARAMETERS = {
    "m_c": 2.0,
    "m_p": 0.2,
    "l": 0.5,
    "g": 9.80665,
    "q": [2.5, 10.0, 0.01, 0.01],
    "q_t": [2.5, 10.0, 0.01, 0.01],
    "r": 1.0,
    "x_ref": [0.0, math.pi, 0.0, 0.0],
    "u_max": 15.0,
    "dummy_weight": 0.1,
}

# Single shooting over a horizon growing to 2 s, 100 stages, 10 GMRES iterations per 1 ms update.
SETTINGS = {
    "sampling_time": 1e-3,
    "zeta": 1000.0,
    "fd_step": 1e-6,
    "kmax": 10,
    "stages": 100,
    "horizon": {"final_length": 2.0, "rate": 1.0},
}


def model():
    """The cart-pole (cart position y, pole angle th, their rates; a force bounded by ±u_max)."""
    y, th, dy, dth, force = sp.symbols("y th dy dth force")
    m_c, m_p, l, g, r, u_max, w = sp.symbols("m_c m_p l g r u_max dummy_weight")
    q, q_t, x_ref = sp.IndexedBase("q"), sp.IndexedBase("q_t"), sp.IndexedBase("x_ref")
    s, c = sp.sin(th), sp.cos(th)
    d = m_c + m_p * s**2
    x = [y, th, dy, dth]
    return cgmres.from_sympy(
        states=x,
        inputs=[force],
        dynamics=[
            dy,
            dth,
            (force + m_p * s * (l * dth**2 + g * c)) / d,
            (-force * c - m_p * l * dth**2 * c * s - (m_c + m_p) * g * s) / (l * d),
        ],
        stage_cost=sum(q[k] * (x[k] - x_ref[k]) ** 2 for k in range(4)) / 2 + r * force**2 / 2,
        terminal_cost=sum(q_t[k] * (x[k] - x_ref[k]) ** 2 for k in range(4)) / 2,
        inequalities=[cgmres.bound(force, lower=-u_max, upper=u_max, dummy=w)],
        parameters=PARAMETERS,
        name="CartPole",
    )
