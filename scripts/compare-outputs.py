#!/usr/bin/env python3
"""Runs the examples of two builds and compares every CSV they write, for a change that should
leave the numbers as they were (a refactoring, a moved buffer).

Usage: scripts/compare-outputs.py BEFORE AFTER [OUT]

BEFORE and AFTER are folders holding the example binaries of each build (copies of
`target/release/examples/{cartpole,hexacopter,mobile_robot,pendubot,chain,haptic_steering,stress}`,
built with `cargo build --release --workspace --examples`). Each example runs once per build,
writing into OUT/before and OUT/after (default /tmp/compare-outputs); then every CSV is compared
cell by cell as text, except the columns that hold measured times (`update_us`), and the exit
codes; columns are matched by name, and those only one build writes are listed, not compared.
Prints each file that differs, with its first differing cell, and exits 1 if any does.
"""

import csv
import pathlib
import subprocess
import sys

RUNS = [
    ("cartpole", []),
    ("cartpole", ["--defaults"]),
    ("cartpole", ["--derived"]),
    ("hexacopter", []),
    ("mobile_robot", []),
    ("pendubot", []),
    ("chain", []),
    ("haptic_steering", ["--quiet"]),
    ("stress", []),
    ("stress", ["--defaults"]),
]

TIMES = {"update_us"}


def run_all(binaries, out):
    """Runs every example; returns their exit codes (the stress suite at defaults exits 1 for
    the runs that miss a criterion, and still writes every file)."""
    codes = []
    for name, args in RUNS:
        folder = out / "-".join([name] + [a.lstrip("-") for a in args])
        cmd = [str(binaries / name), "--out", str(folder)] + args
        done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        codes.append(done.returncode)
    return codes


def first_difference(a, b):
    """The first cell that differs between two CSVs, over the columns both have (by name), or
    None; and the columns only one of them has (not compared)."""
    rows_a = list(csv.reader(open(a, newline="")))
    rows_b = list(csv.reader(open(b, newline="")))
    if not rows_a or not rows_b or len(rows_a) != len(rows_b):
        return "length", set()
    head_a, head_b = rows_a[0], rows_b[0]
    common = [h for h in head_a if h in head_b and h not in TIMES]
    only = set(head_a) ^ set(head_b)
    if not common:
        return "no column in common", only
    pairs = [(head_a.index(h), head_b.index(h), h) for h in common]
    for k, (ra, rb) in enumerate(zip(rows_a[1:], rows_b[1:]), start=1):
        for i, j, h in pairs:
            if ra[i] != rb[j]:
                return f"row {k}, {h}: {ra[i]} against {rb[j]}", only
    return None, only


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    before, after = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    out = pathlib.Path(sys.argv[3] if len(sys.argv) > 3 else "/tmp/compare-outputs")
    codes = run_all(before, out / "before"), run_all(after, out / "after")
    differing = 0
    for (name, args), a, b in zip(RUNS, *codes):
        if a != b:
            differing += 1
            print(f"{name} {' '.join(args)}: exit {a} against {b}")
    files = sorted((out / "before").rglob("*.csv"))
    added = set()
    for a in files:
        b = out / "after" / a.relative_to(out / "before")
        found, only = first_difference(a, b) if b.exists() else ("missing", set())
        added |= only
        if found:
            differing += 1
            print(f"{a.relative_to(out / 'before')}: {found}")
    if added:
        print(f"columns in one build only (not compared): {', '.join(sorted(added))}")
    print(f"{len(files)} CSVs compared, {differing} differ")
    sys.exit(1 if differing else 0)


if __name__ == "__main__":
    main()
