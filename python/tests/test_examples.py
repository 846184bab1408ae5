"""The Python examples (examples/python) run to the end."""

import importlib.util
import os
import pathlib
import subprocess
import sys

import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples" / "python"


@pytest.mark.parametrize(
    "script", ["cartpole_swing_up.py", "tuning_sweep.py", "monte_carlo_dask.py"]
)
def test_the_example_runs(script, tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / script), "--quick"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    if script == "cartpole_swing_up.py" and importlib.util.find_spec("matplotlib"):
        assert (tmp_path / "cartpole.png").stat().st_size > 10_000
