"""A tuning sweep over ζ and kmax for the cart-pole swing-up, every run on every core: how soon
each setting brings the pole upright, its largest ‖F‖ and its median update time.

Run: python examples/python/tuning_sweep.py  (--quick: a smaller grid over 3 s)."""

import argparse
import math

import numpy as np

import cgmres
from cartpole import SETTINGS, model


def time_upright(log, tolerance=0.05):
    """The first time from which the pole stays within `tolerance` of upright (None: never)."""
    if len(log) == 0:
        return None
    away = np.abs(log.x[:, 1] - math.pi) > tolerance
    if away[-1]:
        return None
    last = np.nonzero(away)[0]
    return float(log.t[last[-1] + 1]) if len(last) else float(log.t[0])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    zetas = [300.0, 1000.0] if args.quick else [100.0, 300.0, 1000.0]
    kmaxes = [5, 10] if args.quick else [3, 5, 10, 20]
    duration = 3.0 if args.quick else 8.0

    base = {"settings": SETTINGS, "x0": [0.0] * 4, "u_guess": [0.01], "duration": duration}
    runs = cgmres.grid({"settings.zeta": zetas, "settings.kmax": kmaxes})
    result = cgmres.sweep(model(), runs, base=base)
    print(f"{'zeta':>8} {'kmax':>5} {'upright at':>11} {'max ‖F‖':>9} {'median µs':>10}")
    for run, log in zip(result.runs, result):
        if log is None:
            continue
        up = time_upright(log)
        print(
            f"{run['settings']['zeta']:8.0f} {run['settings']['kmax']:5d} "
            f"{'never' if up is None else f'{up:.2f} s':>11} {np.nanmax(log.error):9.2e} "
            f"{np.median(log.update_time) * 1e6:10.0f}"
        )
    return 0 if all(log is not None and log.ok for log in result) else 1


if __name__ == "__main__":
    raise SystemExit(main())
