"""The record of a simulated run: states, inputs, measurements, interactions, and how it ended."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from core.model.scenario import Scenario, Swarm
from core.results.words import at_time

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]


@dataclasses.dataclass(frozen=True)
class Stop:
    """Why a run ended before its duration.

    Attributes:
        reason: ``"barrier"`` (a state left a barrier's domain or stopped being finite),
            ``"cancelled"`` (the caller asked to stop) or ``"cut short"`` (its process ended before
            the run did, e.g. killed: only the record's whole blocks are there, see ``recorded_stop``).
        t: time of the state (or RK4 stage) where it was found, s.
        condition: for a barrier: ``"collision"``, ``"formation"`` or ``"non-finite"``.
        robots: ids (``group/index``) of the robots involved.
        value: the offending distance or mix-up entry, m (nan where none applies).
        message: a readable sentence, with a hint for barrier stops.
    """

    reason: str
    t: float
    condition: str
    robots: list[str]
    value: float
    message: str


def recorded_stop(record: Any) -> Stop | None:
    """How the run of a record (``core.results.record.Record``) ended: the stop its writer stored, or for a
    record whose run was cut short (no ``states.parquet``: killed, crashed) a ``"cut short"`` stop at
    the time of its last state on disk."""
    import json

    if not record.cut_short:
        found = record.stop_json()
        return None if found in (None, "null") else Stop(**json.loads(found))
    states = record.states()
    if not len(states.get("t", ())):
        return None
    t = float(states["t"][-1])
    return Stop("cut short", t, "", [], float("nan"),
                f"the run was cut short at {at_time(t)}: its process ended before the run did (killed?); "
                "what is here was rebuilt from the whole blocks of its record")  # fmt: skip


class NoTimeline(RuntimeError):
    """A run simulated with ``record=False`` has its summary and measurements, not its states."""


_HEAVY = ("z", "v", "z_d", "v_d", "u_d", "u")
_EVENTS = ("nz_step", "nz_pairs", "nv_step", "nv_pairs", "sat_step", "sat_robots")


class Run:
    """A simulated run at the control period Ts, read from its record (``core.results.record``) on demand.

    States are recorded at t = k Ts for k = 0..S-1; inputs for k = 0..S-2 (the input applied over
    [t_k, t_k + Ts) that led to state k + 1). A run that reached its end has S = K + 1 states.

    The per-state measurements (t, mix-up, distances, tracking error: a few numbers a state) are
    held in memory. The states and inputs are read from the record the first time an attribute
    asks for them, whole (for runs that fit in memory); ``blocks()`` reads them a block of control
    steps at a time (memory: one block) for runs that do not. A run simulated without an output
    folder keeps its record in a temporary folder, removed when the run is closed or dropped.

    Attributes:
        scenario: the scenario as run.
        swarm: its flattened robots.
        t: (S,) times, s.
        z, v: (S, N, 2) positions (m) and velocities (m/s).
        z_d, v_d, u_d: (S, N, 2) desired positions, velocities, accelerations.
        u: (S - 1, N, 2) inputs, m/s^2. In RK4 mode the mean acceleration over the period,
            (v[k+1] - v[k]) / Ts, so that v + Ts u is the velocity reached at the end of it.
        mixup_per_group: (S, n) mix-up index of each group, m.
        mixup_robot: (S,) robot with the largest mix-up entry.
        min_distance: (S,) smallest distance between two robots, m.
        min_pair: (S, 2) the robots at that distance.
        tracking_error: (S,) sqrt(sum over robots of ||z - z^d||^2), m.
        nz_step, nz_pairs: state index and robot pair (i < j) of every pair in N^z (L < R_safe).
        nv_step, nv_pairs: the same for cross-group pairs in the active velocity cone.
        stop: why the run ended early, or None when it reached its duration.
        sat_step, sat_robots: control step and robot of every input clipped by saturation.
        record_path: the record folder (None for a run that kept no timeline: ``record=False``).
        aggregates: the running checks and limits gathered while the run went (None for a run
            opened from a folder: the summary then walks the record block by block).
    """

    def __init__(
        self,
        scenario: Scenario,
        swarm: Swarm,
        record_path: Path | None,
        states: dict[str, Array],
        *,
        stop: Stop | None = None,
        owner: Any = None,
    ) -> None:
        self.scenario = scenario
        self.swarm = swarm
        self.record_path = Path(record_path) if record_path is not None else None
        self.stop = stop
        self.aggregates: Any = None
        self._owner = owner  # a core.results.record.TempRecord, removed with the run
        n_groups = len(swarm.group_names)
        self.t = states["t"]
        self.mixup_robot = states["mixup_robot"]
        self.min_distance = states["min_distance"]
        self.min_pair = np.stack([states["min_i"], states["min_j"]], axis=1).reshape(-1, 2)
        self.tracking_error = states["tracking_error"]
        self.mixup_per_group = np.stack([states[f"mixup_{g}"] for g in range(n_groups)], axis=1).reshape(-1, n_groups)
        self._arrays: dict[str, Array] = {}

    @classmethod
    def from_record(cls, scenario: Scenario, swarm: Swarm, path: Path, *, stop: Stop | None = None,
                    owner: Any = None) -> Run:  # fmt: skip
        """The run whose record is the folder ``path`` (as ``core.simulate`` wrote it)."""
        from core.results.record import Record

        return cls(scenario, swarm, path, Record(path, swarm.n_robots).states(), stop=stop, owner=owner)

    @property
    def record(self) -> Any:
        """The ``core.results.record.Record`` reader of this run."""
        from core.results.record import Record

        if self.record_path is None:
            raise NoTimeline("this run kept no timeline (simulated with record=False, as a sweep does): "
                             "simulate it again without record=False to read its states")  # fmt: skip
        return Record(self.record_path, self.swarm.n_robots)

    def blocks(self) -> Any:
        """The timeline block by block (``core.results.record.Block``: t, z, v, u, cmd, z_d, v_d, u_d)."""
        return self.record.blocks()

    def close(self) -> None:
        """Remove the temporary record (a no-op for a record in an output folder)."""
        self._arrays.clear()
        if self._owner is not None:
            self._owner.close()

    def _load(self) -> None:
        rec = self.record
        n = self.swarm.n_robots
        line = rec.timeline()
        last = rec.last_state()
        for name in ("z", "v", "z_d", "v_d", "u_d"):
            tail = last[name][None] if last is not None else np.zeros((0, n, 2))
            self._arrays[name] = np.concatenate([line[name], tail])
        self._arrays["u"] = line["u"][: max(self.n_states - 1, 0)]  # a cut-short record's last row is a state's

    def _load_events(self) -> None:
        events = self.record.events()
        for kind in ("nz", "nv"):
            self._arrays[f"{kind}_step"], self._arrays[f"{kind}_pairs"] = events[kind]
        self._arrays["sat_step"], self._arrays["sat_robots"] = events["sat"]

    def __getattr__(self, name: str) -> Any:
        if name in _HEAVY or name in _EVENTS:
            arrays = self.__dict__.get("_arrays")
            if arrays is None:
                raise AttributeError(name)
            if name not in arrays:
                self._load() if name in _HEAVY else self._load_events()
            return arrays[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_arrays": {}}

    @property
    def n_states(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_inputs(self) -> int:
        """S - 1: the control steps (timeline rows per robot)."""
        return max(self.n_states - 1, 0)

    @property
    def completed(self) -> bool:
        return self.stop is None

    @property
    def mixup(self) -> Array:
        """(S,) overall mix-up index (max over groups), m."""
        return self.mixup_per_group.max(axis=1) if self.mixup_per_group.size else np.zeros(self.n_states)

    def command_velocity(self) -> Array:
        """(S - 1, N, 2) velocity command v + Ts u sent to the robots, m/s."""
        return self.v[:-1] + self.scenario.params.control_period * self.u
