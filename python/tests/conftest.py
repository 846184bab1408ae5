"""Fixtures: the derived Rust models' closed loops, written by the repository's own examples."""

import csv
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def read_log(path):
    """A CSV written by `cgmres::sim::Log::write_csv` as a dict of columns."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    return {name: body[:, k] for k, name in enumerate(header)}


@pytest.fixture(scope="session")
def derived(tmp_path_factory):
    """`run(example, duration, *flags)`: the CSVs the repository's example `<example>` writes
    (its derived models, compiled by `#[derive(Ocp)]`), by file stem."""
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.fail("cargo is needed to run the derived models' examples")

    def run(example, duration, *flags):
        # Built over the whole workspace, so that its features are the test build's and
        # nothing the tests compiled is compiled again.
        subprocess.run(
            [cargo, "build", "--release", "--quiet", "--workspace", "--example", example],
            cwd=ROOT,
            check=True,
        )
        target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
        out = tmp_path_factory.mktemp(example)
        # Exit 1 is an example's own claim not met over a short run; its logs are written.
        done = subprocess.run(
            [target / "release" / "examples" / example,
             "--out", str(out), "--duration", str(duration), *flags],
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
        )
        assert done.returncode in (0, 1), f"{example} exited with {done.returncode}"
        logs = {p.stem: read_log(p) for p in out.glob("*.csv")}
        assert logs, f"{example} wrote no log"
        return logs

    return run
