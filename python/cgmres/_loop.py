"""Closed loops: `simulate` runs a solver against its plant in Rust and returns a `Log`."""

import warnings

from ._cgmres import Model


class PerformanceWarning(UserWarning):
    """A closed loop that calls Python at every step, and so runs at Python's speed."""


class Log:
    """The record of a closed loop, one row per sample.

    Attributes (numpy arrays, K samples):
      t (K,), x (K, nx) the plant's states, u (K, nu) the inputs the plant received,
      solution_u (K, nu) the solutions' raw first inputs (NaN where an update failed),
      error (K,) ‖F‖ at each update's start, error_after (at the predicted next state),
      error_estimate, error_recovered (after recovery, NaN where none), delivered (‖F‖ of the
      solution the plant's input came from), update_time (s), gmres_iterations, step,
      recovery_evaluations, relaxed (bool), state_fraction, moved (bool: the safety filter
      moved the input);
    and failed_updates, moved_inputs (samples the safety filter moved), failure (None, or
    (t, kind, message) of the first failure: an update, the initialiser, a state that stopped
    being finite), diverged (None, or when the plant's state stopped being finite).
    """

    _FIELDS = (
        "t",
        "x",
        "u",
        "solution_u",
        "error",
        "error_after",
        "error_estimate",
        "error_recovered",
        "delivered",
        "update_time",
        "gmres_iterations",
        "step",
        "recovery_evaluations",
        "relaxed",
        "state_fraction",
        "moved",
        "failed_updates",
        "moved_inputs",
        "failure",
        "diverged",
    )

    def __init__(self, data):
        for k in self._FIELDS:
            setattr(self, k, data[k])

    def __len__(self):
        return len(self.t)

    @property
    def ok(self):
        """Whether the run ended without a failure."""
        return self.failure is None

    def to_dict(self):
        """The log as a dict of its fields."""
        return {k: getattr(self, k) for k in self._FIELDS}

    def __repr__(self):
        end = "ok" if self.failure is None else f"failure at t={self.failure[0]:g}: {self.failure[1]}"
        return f"Log({len(self)} samples, {self.failed_updates} failed updates, {end})"


def _events(events):
    return [[float(t), str(name), value] for (t, name, value) in events]


def simulate(
    solver,
    duration,
    x0,
    *,
    t0=0.0,
    plant=None,
    plant_parameters=None,
    plant_substeps=10,
    on_failure="stop",
    safety_filter=False,
    events=(),
    measure=None,
):
    """Runs an initialised solver in closed loop for `duration` seconds from state `x0`.

    The plant is integrated by RK4 (`plant_substeps` steps per sample, the input held), the
    solver updated at each sample with the measured state. In Rust, the GIL released, where the
    plant is a model: by default the solver's own model, or another `cgmres.Model`, with
    `plant_parameters` (a dict) changed from its own (model mismatch). A Python function
    `plant(t, x, u) -> dx` also works, at Python's speed (a `PerformanceWarning` says so), and
    so does `measure(t, x) -> y`, the measurement the solver receives (noise, a NaN sample;
    the plant's state is not changed by it).

    `events` are parameter changes of the controller's model, `(time, name, value)`, applied at
    the first sample at or after `time` (a setpoint step). `on_failure`: "stop" ends the run at
    a failed update, "hold" holds the last input and goes on. `safety_filter` passes the
    applied input through the solver's safety filter. Ctrl-C stops the run and raises
    KeyboardInterrupt; the solver stays usable. Returns a `Log`.
    """
    python_plant = plant is not None and not isinstance(plant, Model)
    if python_plant or measure is not None:
        warnings.warn(
            "the closed loop calls Python at every step (the plant 4 x plant_substeps times "
            "per sample): it runs at Python's speed; a cgmres.Model plant runs in Rust",
            PerformanceWarning,
            stacklevel=2,
        )
    spec = {
        "t0": float(t0),
        "duration": float(duration),
        "plant_substeps": int(plant_substeps),
        "on_failure": on_failure,
        "safety_filter": bool(safety_filter),
        "events": _events(events),
        "plant_parameters": dict(plant_parameters or {}),
    }
    return Log(solver._simulate(x0, spec, plant, measure))
