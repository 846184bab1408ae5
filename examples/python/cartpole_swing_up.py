"""Cart-pole swing-up from Python: the model as SymPy math compiled at run time, single-shooting
C/GMRES with the default safeguards, the closed loop run in Rust, and a figure.

Run: python examples/python/cartpole_swing_up.py  (writes cartpole.png where matplotlib is
installed; --quick runs 2 s)."""

import argparse
import math

import numpy as np

import cgmres
from cartpole import SETTINGS, model


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--out", default="cartpole.png")
    parser.add_argument("--quick", action="store_true", help="2 s, for a smoke test")
    args = parser.parse_args(argv)
    duration = 2.0 if args.quick else args.duration

    cartpole = model()
    solver = cgmres.SingleShooting(cartpole, SETTINGS)
    x0 = np.zeros(4)
    info = solver.init_zero_horizon(0.0, x0, [0.01])
    print(f"initialised: {info}")
    log = cgmres.simulate(solver, duration, x0)
    print(log)
    angle = log.x[-1, 1]
    print(f"pole angle at {log.t[-1] + 1e-3:.1f} s: {angle:.4f} rad (upright: {math.pi:.4f})")
    print(f"largest ‖F‖: {np.nanmax(log.error):.2e}; median update {np.median(log.update_time) * 1e6:.0f} µs")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure")
        return 0 if log.ok else 1
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    axes[0].plot(log.t, log.x[:, 1], label="θ")
    axes[0].axhline(math.pi, color="gray", linestyle="--", label="π (upright)")
    axes[0].set_ylabel("pole angle (rad)")
    axes[0].legend()
    axes[1].plot(log.t, log.u[:, 0], label="force")
    for bound in (-cartpole["u_max"], cartpole["u_max"]):
        axes[1].axhline(bound, color="gray", linestyle="--")
    axes[1].set_ylabel("force (N)")
    axes[2].semilogy(log.t, log.error)
    axes[2].set_ylabel("‖F‖")
    axes[2].set_xlabel("t (s)")
    fig.suptitle("Cart-pole swing-up: single-shooting C/GMRES from Python")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
    return 0 if log.ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
