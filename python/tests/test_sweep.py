"""`cgmres.sweep`: many closed loops on every core, equal to the same runs one by one, on a Dask
cluster equal to the local sweep, and interrupted by Ctrl-C with the finished runs kept."""

import os
import signal
import threading

import numpy as np
import pytest

import cgmres
from models import CARTPOLE, CARTPOLE_PARAMETERS, CARTPOLE_SINGLE

BASE = {
    "settings": {**cgmres.plain_settings(), **CARTPOLE_SINGLE},
    "x0": [0.0, 0.0, 0.0, 0.0],
    "u_guess": [0.01],
    "duration": 0.2,
}


@pytest.fixture(scope="module")
def model():
    return cgmres.Model(CARTPOLE, parameters=CARTPOLE_PARAMETERS)


@pytest.fixture
def sigint():
    """SIGINT raises KeyboardInterrupt during the test, also in a process started with SIGINT
    ignored (as a shell starts a background job without job control), where Python installs no
    handler of its own."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def runs():
    grid = cgmres.grid({"settings.zeta": [500.0, 1000.0], "settings.kmax": [5, 10]})
    mismatch = [{"plant_parameters": {"m_p": m}} for m in (0.15, 0.25)]
    events = [{"events": [(0.1, "x_ref", [0.3, np.pi, 0.0, 0.0])], "solver": "multiple_shooting"}]
    return grid + mismatch + events


def same(a, b):
    for k in ("t", "x", "u", "solution_u", "error", "error_after", "gmres_iterations", "step"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert a.failure == b.failure


def one_by_one(model, run):
    full = {**BASE, **run, "settings": {**BASE["settings"], **run.get("settings", {})}}
    cls = {"single_shooting": cgmres.SingleShooting, "multiple_shooting": cgmres.MultipleShooting}
    solver = cls[full.get("solver", "single_shooting")](model, full["settings"])
    solver.init_zero_horizon(0.0, full["x0"], full["u_guess"])
    return cgmres.simulate(
        solver, full["duration"], full["x0"],
        plant_parameters=full.get("plant_parameters"), events=full.get("events", ()),
    )


def test_grid_nests_dotted_keys():
    assert cgmres.grid({"settings.kmax": [1, 2], "duration": [3.0]}) == [
        {"settings": {"kmax": 1}, "duration": 3.0},
        {"settings": {"kmax": 2}, "duration": 3.0},
    ]


def test_a_sweep_equals_its_runs_one_by_one(model):
    result = cgmres.sweep(model, runs(), base=BASE, progress=False)
    assert len(result) == 7 and result.finished == 7 and not result.interrupted
    for run, log in zip(runs(), result):
        same(log, one_by_one(model, run))
    assert result.runs[0]["settings"]["zeta"] == 500.0 and result.runs[0]["duration"] == 0.2
    single = cgmres.sweep(model, runs(), base=BASE, threads=1, progress=False)
    for a, b in zip(result, single):
        same(a, b)


def test_a_wrong_run_is_refused_before_any_runs():
    model = cgmres.Model(CARTPOLE, parameters=CARTPOLE_PARAMETERS)
    with pytest.raises(cgmres.SettingsError, match="run 1: .*unknown field `duraton`"):
        cgmres.sweep(model, [{}, {"duraton": 1.0}], base=BASE, progress=False)
    with pytest.raises(ValueError, match="run 0: x0 has 2 values"):
        cgmres.sweep(model, [{"x0": [0.0, 0.0]}], base=BASE, progress=False)


def test_a_failed_initialisation_is_a_failed_run(model):
    # A pole of zero length: f divides by zero, the initialiser's residual is not finite.
    result = cgmres.sweep(model, [{"parameters": {"l": 0.0}}, {}], base=BASE, progress=False)
    failed, fine = result
    assert len(failed) == 0 and failed.failure[0] == 0.0
    assert failed.failure[2].startswith("initialisation: ")
    assert fine.ok and len(fine) == 200


def test_ctrl_c_keeps_the_finished_runs(model, sigint):
    many = [{"duration": 1.0}] * 64
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.warns(UserWarning, match="sweep interrupted"):
            result = cgmres.sweep(model, many, base=BASE, threads=2, progress=False)
    finally:
        timer.cancel()
    assert result.interrupted
    assert 0 < result.finished < 64
    reference = one_by_one(model, {"duration": 1.0})
    for log in result:
        if log is not None:
            same(log, reference)


def test_a_sweep_on_a_dask_cluster_equals_the_local_one(model):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, silence_logs=40,
    ) as cluster, distributed.Client(cluster) as client:
        remote = cgmres.sweep(model, runs(), base=BASE, client=client, progress=False)
    local = cgmres.sweep(model, runs(), base=BASE, progress=False)
    assert remote.finished == 7 and not remote.interrupted
    for a, b in zip(remote, local):
        same(a, b)


def test_ctrl_c_keeps_the_finished_runs_of_a_dask_sweep(model, sigint):
    distributed = pytest.importorskip("distributed")
    many = [{"duration": 1.0}] * 64
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, silence_logs=40,
    ) as cluster, distributed.Client(cluster) as client:
        timer = threading.Timer(2.0, lambda: os.kill(os.getpid(), signal.SIGINT))
        timer.start()
        try:
            with pytest.warns(UserWarning, match="sweep interrupted"):
                result = cgmres.sweep(
                    model, many, base=BASE, client=client, chunk_size=1, progress=False
                )
        finally:
            timer.cancel()
    assert result.interrupted and 0 < result.finished < 64
    reference = one_by_one(model, {"duration": 1.0})
    for log in result:
        if log is not None:
            same(log, reference)
