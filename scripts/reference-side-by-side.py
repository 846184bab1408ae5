#!/usr/bin/env python3
"""The reference C++ implementation's four shipped closed loops against ours, on one machine,
alternated.

Usage: scripts/reference-side-by-side.py REFERENCE_CHECKOUT [ROUNDS]

REFERENCE_CHECKOUT is a checkout of the reference implementation (autogenu-jupyter), with its
`include/` and `examples/cpp/{cartpole,hexacopter,pendubot,mobilerobot}`. Its programs are
built as its CMake files build them in Release with VECTORIZE (g++ -O3 -march=native -DNDEBUG,
C++17), against the system's Eigen 3 (`apt-get install libeigen3-dev`) in place of its Eigen
submodule, in a temporary folder; the checkout is not written to. Ours is
`cargo bench --bench latency`, whose last four rows run the same loops at the reference's
settings (BENCH_PROBLEMS.md).

Each round runs the four reference programs, then our loops, each pinned to one core
(`taskset -c 1` where it exists). Both sides report the mean time per update over their
10,000 updates (the reference's own `TimingProfile`). Printed per problem: the minimum and the
median over the rounds of each side's mean, and the ratio of ours to the reference's.
"""

import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

PROBLEMS = [
    ("cartpole", "cart-pole MS"),
    ("hexacopter", "hexacopter MS"),
    ("pendubot", "pendubot MS"),
    ("mobilerobot", "mobile robot MS"),
]
EIGEN = "/usr/include/eigen3"


def pinned(cmd):
    """`cmd` on one core where taskset exists."""
    return (["taskset", "-c", "1"] if shutil.which("taskset") else []) + cmd


def build_reference(checkout, work):
    """Builds the four reference programs in `work`; returns their paths by problem."""
    if not os.path.isdir(os.path.join(EIGEN, "Eigen")):
        sys.exit(f"Eigen 3 not found in {EIGEN} (apt-get install libeigen3-dev)")
    include = os.path.join(work, "include")
    shutil.copytree(os.path.join(checkout, "include"), include)
    eigen = os.path.join(include, "cgmres", "thirdparty", "eigen")
    shutil.rmtree(eigen, ignore_errors=True)
    os.symlink(EIGEN, eigen)
    programs = {}
    for name, _ in PROBLEMS:
        source = os.path.join(checkout, "examples", "cpp", name)
        out = os.path.join(work, name)
        flags = ["-O3", "-march=native", "-DNDEBUG", "-std=c++17", "-w"]
        subprocess.run(
            ["g++", *flags, "-I", include, "-I", source, os.path.join(source, "main.cpp"),
             "-o", out],
            check=True,
        )
        programs[name] = out
    return programs


def build_ours():
    """Builds our latency benchmark; returns its executable."""
    cmd = ["cargo", "bench", "--bench", "latency", "--no-run", "--message-format=json"]
    lines = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    for line in lines.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg["target"]["name"] == "latency":
            if msg.get("executable"):
                return msg["executable"]
    sys.exit("the latency benchmark's executable was not found")


def reference_mean(program):
    """The reference program's mean time per update, µs."""
    out = subprocess.run(pinned([program]), check=True, capture_output=True, text=True).stdout
    ms = re.search(r"average time:\s*([0-9.eE+-]+)\s*\[ms\]", out)
    if not ms:
        sys.exit(f"{program} printed no average time")
    return float(ms.group(1)) * 1e3


def our_means(executable):
    """Our reference-loop rows' mean times per update, µs, by row label."""
    out = subprocess.run(
        pinned([executable, "--bench"]), check=True, capture_output=True, text=True
    ).stdout
    means = {}
    for _, label in PROBLEMS:
        row = re.search(re.escape(label) + r", the reference's loop\s+(\d+) updates:.*?mean\s+([0-9.]+)", out)
        if not row:
            sys.exit(f"no row for {label} in the latency benchmark's output")
        if int(row.group(1)) != 10000:
            sys.exit(f"{label}: the loop stopped after {row.group(1)} updates")
        means[label] = float(row.group(2))
    return means


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    checkout = sys.argv[1]
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    executable = build_ours()
    with tempfile.TemporaryDirectory() as work:
        programs = build_reference(checkout, work)
        theirs = {name: [] for name, _ in PROBLEMS}
        ours = {label: [] for _, label in PROBLEMS}
        for _ in range(rounds):
            for name, _ in PROBLEMS:
                theirs[name].append(reference_mean(programs[name]))
            for label, mean in our_means(executable).items():
                ours[label].append(mean)
    print(f"mean µs per update over 10,000 updates, {rounds} rounds alternated (min / median)")
    for name, label in PROBLEMS:
        r, o = theirs[name], ours[label]
        ratio_min, ratio_med = min(o) / min(r), statistics.median(o) / statistics.median(r)
        print(
            f"  {label:<16} reference {min(r):6.1f} / {statistics.median(r):6.1f}   "
            f"ours {min(o):6.1f} / {statistics.median(o):6.1f}   "
            f"ratio {ratio_min:.3f} / {ratio_med:.3f}"
        )


if __name__ == "__main__":
    main()
