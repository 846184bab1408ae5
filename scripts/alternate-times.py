#!/usr/bin/env python3
"""Alternated timing of two or more builds of the `instructions` example, for A/B comparisons
on a shared, noisy machine.

Usage: scripts/alternate-times.py CASE UPDATES RUNS BINARY [BINARY ...]

Runs each binary RUNS times, `CASE --updates UPDATES`, rotating the order every round, pinned to
one core (`taskset -c 1` where it exists), and reads each run's CPU time (user + system) from
the kernel. It also times `--updates 0` (the set-up and warm-up) the same way, and subtracts its
minimum. Then it prints, per binary, the minimum and the median time per update, and their
ratios to the first binary's.

The machine's noise only adds time, so the minimum is the robust figure when the medians drift
(as they did by up to 1.6 times on 2026-12-23). Quote both.
"""

import os
import shutil
import statistics
import subprocess
import sys


def cpu_seconds(binary, case, updates):
    """CPU time of one run of the binary, user + system."""
    cmd = [binary, case, "--updates", str(updates)]
    if shutil.which("taskset"):
        cmd = ["taskset", "-c", "1"] + cmd
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    if status != 0:
        sys.exit(f"{' '.join(cmd)} failed ({status})")
    return usage.ru_utime + usage.ru_stime


def alternated(binaries, case, updates, runs):
    """Times per binary, the order rotated every round."""
    times = [[] for _ in binaries]
    for r in range(runs):
        for i in range(len(binaries)):
            j = (i + r) % len(binaries)
            times[j].append(cpu_seconds(binaries[j], case, updates))
    return times


def main():
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    case, updates, runs, binaries = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4:]
    base = [min(t) for t in alternated(binaries, case, 0, max(runs // 2, 3))]
    full = alternated(binaries, case, updates, runs)
    rows = []
    for b, t in zip(base, full):
        per = [(x - b) / updates * 1e6 for x in t]
        rows.append((min(per), statistics.median(per)))
    m0, d0 = rows[0]
    print(f"{case}, {updates} updates, {runs} runs each (µs per update; ratio to the first):")
    for binary, (m, d) in zip(binaries, rows):
        print(f"  min {m:8.2f} ({m / m0:.3f})  median {d:8.2f} ({d / d0:.3f})  {binary}")


if __name__ == "__main__":
    main()
