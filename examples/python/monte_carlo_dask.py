"""A Monte Carlo robustness study of the cart-pole swing-up on a Dask cluster: the plant's pole
mass and length drawn within ±20 % of the controller's model, each run a closed loop in Rust on
a worker; the share of runs that bring the pole upright.

Run: python examples/python/monte_carlo_dask.py  (a local cluster of two workers; --scheduler
ADDRESS uses a running cluster; --quick: 8 runs over 3 s)."""

import argparse
import math

import numpy as np

import cgmres
from cartpole import PARAMETERS, SETTINGS, model


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--scheduler", help="the address of a running Dask scheduler")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    n = 8 if args.quick else args.runs
    duration = 3.0 if args.quick else 8.0

    from distributed import Client, LocalCluster

    rng = np.random.default_rng(2026)
    runs = [
        {
            "plant_parameters": {
                "m_p": PARAMETERS["m_p"] * rng.uniform(0.8, 1.2),
                "l": PARAMETERS["l"] * rng.uniform(0.8, 1.2),
            }
        }
        for _ in range(n)
    ]
    base = {"settings": SETTINGS, "x0": [0.0] * 4, "u_guess": [0.01], "duration": duration}
    if args.scheduler:
        client, cluster = Client(args.scheduler), None
    else:
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    try:
        result = cgmres.sweep(model(), runs, base=base, client=client)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    upright = [
        log is not None and log.ok and abs(log.x[-1, 1] - math.pi) < 0.05 for log in result
    ]
    print(f"{sum(upright)} of {n} mismatched plants brought upright within 0.05 rad")
    worst = max(
        (abs(r["plant_parameters"]["l"] / PARAMETERS["l"] - 1), i) for i, r in enumerate(result.runs)
    )
    print(f"largest length mismatch {worst[0]:.0%}: {'upright' if upright[worst[1]] else 'not upright'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
