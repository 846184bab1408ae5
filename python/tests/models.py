"""The test models, defined from Python: the cart-pole and the hexacopter of the reference
benchmark (BENCH_PROBLEMS.md) as text with Python-syntax expressions, with the derived Rust
models' parameters; the cart-pole from SymPy, its parameters and settings are the Python
examples' (examples/python/cartpole.py)."""

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "examples" / "python"))

import cartpole as cartpole_example  # noqa: E402

CARTPOLE = """
#[ocp(states(y, th, dy, dth), inputs(force))]
#[ocp(
    let s = "sin(th)",
    let c = "cos(th)",
    let d = "m_c + m_p*s*s",
    dynamics(
        y = "dy",
        th = "dth",
        dy = "(force + m_p*s*(l*dth**2 + g*c))/d",
        dth = "(-force*c - m_p*l*dth**2*c*s - (m_c + m_p)*g*s)/(l*d)",
    ),
    stage_cost = "0.5*(q[0]*(y - x_ref[0])**2 + q[1]*(th - x_ref[1])**2 + q[2]*(dy - x_ref[2])**2 + q[3]*(dth - x_ref[3])**2) + 0.5*r*force**2",
    terminal_cost = "0.5*(q_t[0]*(y - x_ref[0])**2 + q_t[1]*(th - x_ref[1])**2 + q_t[2]*(dy - x_ref[2])**2 + q_t[3]*(dth - x_ref[3])**2)",
    inequality("force", lower = "-u_max", upper = "u_max", dummy = "dummy_weight"),
)]
struct CartPole {
    m_c: f64,
    m_p: f64,
    l: f64,
    g: f64,
    q: [f64; 4],
    q_t: [f64; 4],
    r: f64,
    x_ref: [f64; 4],
    u_max: f64,
    dummy_weight: f64,
}
"""

CARTPOLE_PARAMETERS = cartpole_example.PARAMETERS

# The reference's single-shooting settings (a horizon growing to 2 s over 100 stages) over the
# plain algorithm (Euler prediction, no recovery) where the tests say so.
CARTPOLE_SINGLE = cartpole_example.SETTINGS
CARTPOLE_MULTIPLE = {**CARTPOLE_SINGLE, "fd_step": 1e-8, "kmax": 5, "horizon": {"final_length": 2.0, "rate": 0.0}}


def _hexacopter_cost(q):
    terms = [
        "(px - xr)**2", "(py - yr)**2", "(pz - zr)**2", "phi**2", "theta**2", "psi**2",
        "(vx - vxr)**2", "(vy - vyr)**2", "(vz - vzr)**2", "dphi**2", "dtheta**2", "dpsi**2",
    ]
    return " + ".join(f"{q}[{k}]*{term}" for k, term in enumerate(terms))


HEXACOPTER = f"""
#[ocp(
    states(px, py, pz, phi, theta, psi, vx, vy, vz, dphi, dtheta, dpsi),
    inputs(u0, u1, u2, u3, u4, u5)
)]
#[ocp(
    let u_1 = "u0 + u1 + u2 + u3 + u4 + u5",
    let u_2 = "l*(-u0/2 - u1 - u2/2 + u3/2 + u4 + u5/2)",
    let u_3 = "l*(sqrt(3)/2)*(-u0 + u2 + u3 - u5)",
    let u_4 = "k*(-u0 + u1 - u2 + u3 - u4 + u5) - gamma*dpsi",
    let xr = "sin(2*t)",
    let yr = "1 - cos(2*t)",
    let zr = "z_ref + 2*sin(t)",
    let vxr = "2*cos(2*t)",
    let vyr = "2*sin(2*t)",
    let vzr = "2*cos(t)",
    let hover = "m*g/6",
    dynamics(
        px = "vx", py = "vy", pz = "vz", phi = "dphi", theta = "dtheta", psi = "dpsi",
        vx = "(cos(psi)*sin(theta)*cos(phi) + sin(psi)*sin(phi))*u_1/m",
        vy = "(sin(psi)*sin(theta)*cos(phi) - cos(psi)*sin(phi))*u_1/m",
        vz = "-g + cos(phi)*cos(theta)*u_1/m",
        dphi = "((i_yy - i_zz)/i_xx)*dtheta*dpsi + u_2/i_xx",
        dtheta = "((i_zz - i_xx)/i_yy)*dphi*dpsi + u_3/i_yy",
        dpsi = "((i_xx - i_yy)/i_zz)*dphi*dtheta + u_4/i_zz",
    ),
    stage_cost = "0.5*({_hexacopter_cost('q')}) + 0.5*r*((u0 - hover)**2 + (u1 - hover)**2 + (u2 - hover)**2 + (u3 - hover)**2 + (u4 - hover)**2 + (u5 - hover)**2)",
    terminal_cost = "0.5*({_hexacopter_cost('q')})",
    inequality(u0, lower = u_min, upper = u_max, dummy = 0.1),
    inequality(u1, lower = u_min, upper = u_max, dummy = 0.1),
    inequality(u2, lower = u_min, upper = u_max, dummy = 0.1),
    inequality(u3, lower = u_min, upper = u_max, dummy = 0.1),
    inequality(u4, lower = u_min, upper = u_max, dummy = 0.1),
    inequality(u5, lower = u_min, upper = u_max, dummy = 0.1),
)]
struct Hexacopter {{
    m: f64, l: f64, k: f64, i_xx: f64, i_yy: f64, i_zz: f64, gamma: f64, g: f64, z_ref: f64,
    q: [f64; 12], r: f64, u_min: f64, u_max: f64,
}}
"""

HEXACOPTER_PARAMETERS = {
    "m": 1.44,
    "l": 0.23,
    "k": 1.6e-09,
    "i_xx": 0.0348,
    "i_yy": 0.0459,
    "i_zz": 0.0977,
    "gamma": 0.01,
    "g": 9.80665,
    "z_ref": 5.0,
    "q": [1.0, 1.0, 1.0, 0.01, 0.01, 0.0, 0.01, 0.01, 0.01, 0.1, 0.1, 0.001],
    "r": 0.01,
    "u_min": 0.144,
    "u_max": 6.0,
}

# The reference's multiple-shooting settings: a horizon growing to 1 s over 50 stages.
HEXACOPTER_MULTIPLE = {
    "sampling_time": 1e-3,
    "zeta": 1000.0,
    "fd_step": 1e-8,
    "kmax": 5,
    "stages": 50,
    "horizon": {"final_length": 1.0, "rate": 1.0},
}


def cartpole_sympy():
    """The cart-pole of the Python examples, from SymPy (`examples/python/cartpole.py`)."""
    return cartpole_example.model()
