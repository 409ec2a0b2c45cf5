"""Recording a run as it goes: the per-step callback's view (``StepInfo``) and the ``Recorder`` that
the loop (``core.sim.loop``) feeds state by state, whatever the controller. It writes the record
(``core.results.record``), keeps the per-state measurements, runs the checks and the limit tracker on
the fly, and hands back the ``Run``. Kept apart from the record's reader so that ``core.results.run``
-> ``core.results.record`` stays one way.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from core.model.scenario import Scenario, Swarm
from core.results.record import RecordWriter, TempRecord

if TYPE_CHECKING:
    from core.checks.dynamic import RunChecker
    from core.control.controller import ControlOutput
    from core.results import measures

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]

@dataclasses.dataclass(frozen=True)
class StepInfo:
    """What a per-step callback sees after state k has been computed.

    Attributes:
        k: state index; t = k Ts.
        n_steps: K, the number of control steps of the whole run.
        t: time, s.
        z, v: (N, 2) state.
        z_d: (N, 2) desired positions.
        v_d: (N, 2) desired velocities.
        output: the controller's output at this state (its input u drives the next period).
        measurement: the measurements of this state.
        checker: the run's checks (``core.checks.dynamic.RunChecker``), this state included: read
            ``checker.flags_so_far()``, never add states to it.
    """

    k: int
    n_steps: int
    t: float
    z: Array
    v: Array
    z_d: Array
    v_d: Array
    output: ControlOutput
    measurement: measures.Measurement
    checker: RunChecker


StepCallback = Callable[[StepInfo], "bool | None"]


class Recorder:
    """Records a run as it goes: the timeline into a ``RecordWriter`` block by block, the per-state
    measurements in memory (a few numbers a state), and the running checks (``RunChecker``) and
    limit aggregates the summary is made of. The loop feeds it, whatever the controller.

    Args:
        scenario: the scenario being run.
        swarm: its robots.
        path: the record folder; None for a temporary one removed with the run; False for no
            timeline at all (a sweep's run: the summary and the per-state measurements only).
    """

    def __init__(self, scenario: Scenario, swarm: Swarm, path: str | os.PathLike[str] | None | bool = None) -> None:
        from core.checks.dynamic import RunChecker
        from core.checks.limits import LimitTracker

        self.scenario = scenario
        self.swarm = swarm
        self.temp = TempRecord() if path is None else None
        target = self.temp.path if self.temp else path
        self.writer = None if path is False else RecordWriter(target, swarm, scenario.params.control_period)
        self.checker = RunChecker(scenario, swarm)
        self.limits = LimitTracker(scenario, swarm)
        self.meas: list[measures.Measurement] = []
        self.t: list[float] = []
        self._pending: tuple[float, Array, Array, Array, Array, Array] | None = None
        self._row: tuple[float, ...] = ()
        self._sat: IndexArray = np.zeros(0, np.int64)

    def add_state(
        self, t: float, z: Array, v: Array, z_d: Array, v_d: Array, u_d: Array, out: ControlOutput,
        measured: tuple[Array, int, float] | None = None,
    ) -> measures.Measurement:
        """State k at t and the controller's output there. ``measured``: its (mix-up per group, robot of the
        largest entry, tracking error) when already measured (a batch measures all its runs at once,
        ``core.sim.batch``), else measured here (``core.results.measures``)."""
        from core.results import measures

        k = len(self.t)
        if measured is None:
            per_group, worst = measures.mixup_per_group(self.swarm, out.mixup)
            tracking = measures.tracking_error(z, z_d)
        else:
            per_group, worst, tracking = measured
        dist, i, j = out.nearest
        measurement = measures.Measurement(per_group, worst, dist, (i, j), tracking)
        self.meas.append(measurement)
        self.t.append(t)
        if self.writer is not None:
            self.writer.add_events(k, "nz", out.nz_pairs)
            self.writer.add_events(k, "nv", out.nv_active_pairs)
        self._sat = np.asarray(out.saturated, dtype=np.int64).ravel()
        self.checker.add_state(
            k, t, z=z, v=v, z_d=z_d, v_d=v_d, mix=out.mixup, nz_pairs=out.nz_pairs, nv_pairs=out.nv_active_pairs,
            min_distance=float(dist), min_pair=(int(i), int(j)),
        )  # fmt: skip
        self._pending = (t, z, v, z_d, v_d, u_d)
        if self.writer is not None:  # the row only goes to the record
            self._row = (t, measurement.mixup_robot, float(dist), int(i), int(j), measurement.tracking_error,
                         *(float(x) for x in per_group))  # fmt: skip  (core.results.record.state_columns)
        return measurement

    def keep_state(
        self, t: float, z: Array, v: Array, z_d: Array, v_d: Array, u_d: Array, nz_pairs: IndexArray,
        nv_pairs: IndexArray, saturated: IndexArray, row: tuple[float, ...],
    ) -> None:
        """The record's part of ``add_state`` for a state measured and checked elsewhere (a batch measures and
        checks all its runs at once, ``core.sim.batch_recorder.BatchRecorder``): its events, and its row
        (``core.results.record.state_columns``) for ``add_input`` to complete."""
        k = len(self.t)
        self.t.append(t)
        if self.writer is not None:
            self.writer.add_events(k, "nz", nz_pairs)
            self.writer.add_events(k, "nv", nv_pairs)
        self._sat = np.asarray(saturated, dtype=np.int64).ravel()
        self._pending = (t, z, v, z_d, v_d, u_d)
        self._row = row

    @property
    def saturated(self) -> IndexArray:
        """The robots whose input at the last state added was clipped (saturation)."""
        return self._sat

    def add_input(self, u: Array, limits: bool = True) -> None:
        """The input applied over the period after the last state added (it completes that state's row).
        ``limits``: False when the limit tracker is fed otherwise (a batch feeds every run's at once,
        ``core.sim.batch_recorder.BatchLimits``)."""
        assert self._pending is not None, "add_input before add_state"
        t, z, v, z_d, v_d, u_d = self._pending
        k = len(self.t) - 1
        if self.writer is not None:
            if self._sat.size:  # a clipped input counts only if it was applied
                self.writer.add_events(k, "sat", self._sat)
            self.writer.add_step(t, z, v, u, z_d, v_d, u_d, self._row)
        if limits:
            self.limits.add_step(k, t, v, u, self._sat)
        self._pending = None

    def finish(self, scenario: Scenario, stop: Any, states: dict[str, Array] | None = None) -> Any:
        """The run, its record finished. ``states``: the per-state measurements (``Run.states``) when they were
        kept elsewhere (a batch's, ``core.sim.batch_recorder.BatchRecorder``), else the ones added here."""
        from core.results.run import Run

        if states is None:
            states = self.states()
        last = None
        if self._pending is not None:
            _, z, v, z_d, v_d, u_d = self._pending
            last = {"z": z, "v": v, "z_d": z_d, "v_d": v_d, "u_d": u_d}
        if self.writer is not None:
            self.writer.finish(states, last, stop_json(stop))
        path = self.writer.path if self.writer is not None else None
        run = Run(scenario, self.swarm, path, states, stop=stop, owner=self.temp)
        run.aggregates = Aggregates(self.checker, self.limits)
        return run

    def states(self) -> dict[str, Array]:
        """The per-state measurements added so far, as ``Run.states``."""
        n_groups = len(self.swarm.group_names)
        states = {
            "t": np.array(self.t, dtype=np.float64),
            "mixup_robot": np.array([m.mixup_robot for m in self.meas], dtype=np.int64),
            "min_distance": np.array([m.min_distance for m in self.meas], dtype=np.float64),
            "min_i": np.array([m.min_pair[0] for m in self.meas], dtype=np.int64),
            "min_j": np.array([m.min_pair[1] for m in self.meas], dtype=np.int64),
            "tracking_error": np.array([m.tracking_error for m in self.meas], dtype=np.float64),
        }
        mix = np.array([m.mixup_per_group for m in self.meas], dtype=np.float64).reshape(-1, n_groups)
        for g in range(n_groups):
            states[f"mixup_{g}"] = np.ascontiguousarray(mix[:, g])
        return states


def stop_json(stop: Any) -> str:
    """A ``core.results.run.Stop`` (or None) as the JSON the record keeps of how the run ended."""
    return json.dumps(None if stop is None else dataclasses.asdict(stop))


@dataclasses.dataclass
class Aggregates:
    """What the summary needs, gathered while the run went: the checker and the limits."""

    checker: Any  # core.checks.dynamic.RunChecker
    limits: Any  # core.checks.limits.LimitTracker
