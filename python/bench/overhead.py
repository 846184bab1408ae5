"""What a call from Python adds to an update: the cart-pole in single shooting at the reference
settings (N = 100, kmax = 10, the plain algorithm), each `solver.update(t, x)` timed from Python
beside the update's own time measured inside Rust (`UpdateInfo.elapsed`), alternating the two
ways of calling in blocks; and `cgmres.simulate`'s wall time per sample beside its updates'.

Run: python python/bench/overhead.py [--updates 20000]
"""

import argparse
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))

import cgmres  # noqa: E402
from models import CARTPOLE, CARTPOLE_PARAMETERS, CARTPOLE_SINGLE  # noqa: E402


def started():
    model = cgmres.Model(CARTPOLE, parameters=CARTPOLE_PARAMETERS)
    solver = cgmres.SingleShooting(model, {**cgmres.plain_settings(), **CARTPOLE_SINGLE})
    solver.init_zero_horizon(0.0, np.zeros(4), [0.01])
    return solver


def python_calls(solver, k0, n, x):
    """n updates called from Python: per call, the wall time around the call and the update's
    own elapsed time, in µs."""
    wall, inside = np.empty(n), np.empty(n)
    clock = time.perf_counter_ns
    for i in range(n):
        t = (k0 + i) * 1e-3
        start = clock()
        info = solver.update(t, x)
        wall[i] = (clock() - start) / 1e3
        inside[i] = info.elapsed * 1e6
    return wall, inside


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=20000)
    parser.add_argument("--blocks", type=int, default=10)
    args = parser.parse_args()
    solver = started()
    x = np.array([0.0, 0.1, 0.0, 0.0])
    python_calls(solver, 0, 1000, x)  # warm up
    n = args.updates // args.blocks
    walls, insides = [], []
    for b in range(args.blocks):
        wall, inside = python_calls(solver, 1000 + b * n, n, x)
        walls.append(wall)
        insides.append(inside)
    wall, inside = np.concatenate(walls), np.concatenate(insides)
    extra = wall - inside
    print(f"cart-pole SS, N = 100, kmax = 10: {len(wall)} updates called from Python")
    print(f"  update inside Rust   median {np.median(inside):8.2f} µs   min {inside.min():8.2f} µs")
    print(f"  call from Python     median {np.median(wall):8.2f} µs   min {wall.min():8.2f} µs")
    print(f"  the call's overhead  median {np.median(extra):8.2f} µs   min {extra.min():8.2f} µs")
    print(f"  per-block medians of the overhead: {', '.join(f'{np.median(w - i):.2f}' for w, i in zip(walls, insides))} µs")

    solver = started()
    duration = 2.0
    start = time.perf_counter()
    log = cgmres.simulate(solver, duration, np.zeros(4))
    elapsed = time.perf_counter() - start
    samples = len(log)
    print(f"cgmres.simulate, {samples} samples: {elapsed / samples * 1e6:.1f} µs per sample, of which "
          f"updates {log.update_time.sum() / samples * 1e6:.1f} µs (the rest: the plant's 10 RK4 "
          f"steps and the log)")


if __name__ == "__main__":
    main()
