"""Sweeps: many closed loops of one model, on every core (Rust threads) or on a Dask cluster."""

import copy
import itertools
import warnings

from . import _cgmres
from ._loop import Log


def grid(axes):
    """Every combination of the values in `axes`, a dict of key → list of values, as a list of
    runs for `sweep`. A dotted key sets a nested one: `grid({"settings.zeta": [100, 1000],
    "settings.kmax": [5, 10]})` gives four runs, each with a `settings` dict."""
    keys = list(axes)
    runs = []
    for combination in itertools.product(*(axes[k] for k in keys)):
        run = {}
        for key, value in zip(keys, combination):
            _set_dotted(run, key, value)
        runs.append(run)
    return runs


def _set_dotted(d, key, value):
    *path, last = key.split(".")
    for p in path:
        d = d.setdefault(p, {})
    d[last] = value


def _merge(base, run):
    """`run` over `base`, dicts merged key by key at every depth."""
    out = copy.deepcopy(base)
    for k, v in run.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _plain(run):
    """A run with its events as lists (what the Rust side reads)."""
    run = dict(run)
    if "events" in run:
        run["events"] = [[float(t), str(n), v] for (t, n, v) in run["events"]]
    return run


class Sweep:
    """The result of a sweep: `logs` (a `Log` per run, in the order of `runs`, or None for a run
    that did not finish because the sweep was interrupted), `runs` (each run's full
    description), `interrupted` (Ctrl-C). Indexing and iteration go over `logs`."""

    def __init__(self, runs, logs, interrupted):
        self.runs = runs
        self.logs = logs
        self.interrupted = interrupted

    def __len__(self):
        return len(self.logs)

    def __getitem__(self, i):
        return self.logs[i]

    def __iter__(self):
        return iter(self.logs)

    @property
    def finished(self):
        """How many runs finished."""
        return sum(log is not None for log in self.logs)

    def __repr__(self):
        state = ", interrupted" if self.interrupted else ""
        return f"Sweep({self.finished} of {len(self.logs)} runs finished{state})"


def _progress_bar(total, progress):
    if not progress or total < 2:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc="cgmres sweep", unit="run")


def _run_chunk(model, runs):
    """A Dask task: runs of `model` on the worker, one thread (the cluster is the parallelism)."""
    logs, _ = _cgmres.sweep(model, runs, 1, None)
    return logs


def sweep(model, runs, *, base=None, threads=None, client=None, progress=True, chunk_size=None):
    """Runs a closed loop for each run in `runs`, each a dict over `base` (merged key by key):

      solver: "single_shooting" (default) or "multiple_shooting"; settings: a dict with serde's
      names (as for the solver classes); parameters: the controller model's parameters over
      `model`'s own; x0; u_guess; init: "auto" (zero-horizon for a growing horizon, Newton-GMRES
      otherwise), "zero_horizon", "newton_gmres" or "dense_newton"; init_settings;
      and the closed loop's t0, duration, plant_substeps, on_failure, safety_filter, events
      (as `simulate`'s) and plant_parameters (the plant is `model` with these changed: a
      Monte Carlo study of model mismatch draws them).

    Locally the runs go over `threads` threads (all cores by default) in Rust. Given a Dask
    `client`, they are sent to its workers in chunks of `chunk_size` runs (about four chunks per
    worker by default). The results are identical either way (every run is deterministic; only
    the measured `update_time` differs). A progress bar is shown with tqdm where installed
    (`progress=False`: none). Ctrl-C stops the sweep: the runs already finished are returned,
    the others are None, with a warning. Returns a `Sweep`.
    """
    base = base or {}
    full = [_merge(base, run) for run in runs]
    plain = [_plain(run) for run in full]
    bar = _progress_bar(len(plain), progress)
    try:
        if client is None:
            logs, interrupted = _local(model, plain, threads, bar)
        else:
            logs, interrupted = _dask(client, model, plain, chunk_size, bar)
    finally:
        if bar is not None:
            bar.close()
    if interrupted:
        done = sum(log is not None for log in logs)
        warnings.warn(
            f"sweep interrupted: {done} of {len(logs)} runs finished; the others are None",
            stacklevel=2,
        )
    return Sweep(full, [None if log is None else Log(log) for log in logs], interrupted)


def _local(model, runs, threads, bar):
    seen = [0]

    def advance(done):
        bar.update(done - seen[0])
        seen[0] = done

    return _cgmres.sweep(model, runs, threads, advance if bar is not None else None)


def _dask(client, model, runs, chunk_size, bar):
    from distributed import as_completed

    if chunk_size is None:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        chunk_size = max(1, -(-len(runs) // (4 * workers)))
    chunks = [runs[i : i + chunk_size] for i in range(0, len(runs), chunk_size)]
    results = [None] * len(chunks)
    futures = []
    interrupted = False
    try:
        futures = [client.submit(_run_chunk, model, chunk, pure=False) for chunk in chunks]
        where = {f.key: i for i, f in enumerate(futures)}
        for future in as_completed(futures):
            i = where[future.key]
            results[i] = future.result()
            if bar is not None:
                bar.update(len(chunks[i]))
    except KeyboardInterrupt:
        interrupted = True
        client.cancel([f for f in futures if not f.done()])
        # Chunks that finished while the interrupt came are kept too.
        for i, f in enumerate(futures):
            if results[i] is None and f.status == "finished":
                results[i] = f.result()
    logs = []
    for chunk, result in zip(chunks, results):
        logs.extend(result if result is not None else [None] * len(chunk))
    return logs, interrupted
