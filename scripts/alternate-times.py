#!/usr/bin/env python3
"""Alternated timing of two or more builds of the `instructions` example, for A/B comparisons
on a shared, noisy machine.

Usage: scripts/alternate-times.py CASE UPDATES RUNS BINARY [BINARY ...]
       scripts/alternate-times.py --batches CASE BATCHES RUNS BINARY [BINARY ...]

Runs each binary RUNS times, `CASE --updates UPDATES`, rotating the order every round, pinned to
one core (`taskset -c 1` where it exists), and reads each run's CPU time (user + system) from
the kernel. It also times `--updates 0` (the set-up and warm-up) the same way, and subtracts its
minimum. Then it prints, per binary, the minimum and the median time per update, and their
ratios to the first binary's.

The machine's noise only adds time, so the minimum is the robust figure when the medians drift
(as they did by up to 1.6 times on 2026-12-23). Quote both.

With `--batches`, each run times BATCHES batches of 20 updates inside the process
(`--batches` of the example) rather than the whole run: the minimum, the 10th percentile and the
median of its batches. The script prints, per binary, the minimum over the runs of the first
two and the median of the medians. Noise that comes in bursts then misses some batches of every
run, where a whole run's time takes all of it (on 2026-12-25 the whole-run minima moved by 7 %).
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


def batch_times(binary, case, batches):
    """The minimum, 10th percentile and median per update of one run's timed batches."""
    cmd = [binary, case, "--batches", str(batches)]
    if shutil.which("taskset"):
        cmd = ["taskset", "-c", "1"] + cmd
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return [float(v) for v in out.split()]


def alternated(binaries, case, updates, runs, measure=cpu_seconds):
    """Measurements per binary, the order rotated every round."""
    times = [[] for _ in binaries]
    for r in range(runs):
        for i in range(len(binaries)):
            j = (i + r) % len(binaries)
            times[j].append(measure(binaries[j], case, updates))
    return times


def batched(case, batches, runs, binaries):
    """The `--batches` comparison."""
    rows = []
    for t in alternated(binaries, case, batches, runs, batch_times):
        low, p10 = min(v[0] for v in t), min(v[1] for v in t)
        rows.append((low, p10, statistics.median(v[2] for v in t)))
    first = rows[0]
    print(f"{case}, {batches} batches of 20 updates, {runs} runs each "
          "(µs per update; ratio to the first):")
    names = ("min", "p10", "median")
    for binary, row in zip(binaries, rows):
        cells = [f"{n} {v:8.2f} ({v / f:.3f})" for n, v, f in zip(names, row, first)]
        print("  " + "  ".join(cells) + f"  {binary}")


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--batches":
        if len(sys.argv) < 6:
            sys.exit(__doc__)
        batched(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5:])
        return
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
