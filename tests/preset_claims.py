"""Independent checks of what a run shows, from its timeline file and its scenario.json alone.

Nothing here calls ``core.checks.summary``, ``core.checks.dynamic`` or the recorder's measurements: the mix-up
index is recomputed from positions and a Laplacian built from the edge lists of scenario.json, the
distances from positions, the tracking error from the position columns, and a barrier stop from
the ZOH formula. Definitions: /work/shared/spec/controller-notes.md (6)-(8); (8) in metres, per robot:
every robot within the tolerance of its desired position over the final settle window.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import numpy.typing as npt
import scipy.sparse
import scipy.spatial

from tests.timeline_reader import Timeline, read_timeline

Array = npt.NDArray[np.float64]
TABLE1 = {"robot_radius": 0.12, "safe_radius": 0.36, "sense_radius": 10.0, "epsilon": 0.1, "control_period": 0.1}


def tracking_tolerance(doc: dict, params: dict) -> float:
    """(8)'s tolerance of a scenario document, m: its ``tracking_tolerance``, else TRACKING_FRACTION R_safe."""
    given = doc.get("tracking_tolerance")
    return float(given) if given is not None else TRACKING_FRACTION * params["safe_radius"]


TRACKING_FRACTION = 0.1
"""(8)'s default tolerance, as a fraction of R_safe (the scenario's ``tracking_tolerance`` overrides it)."""


def _edges(graph, m: int) -> list[tuple[int, int]]:
    if isinstance(graph, list):
        return [(int(a), int(b)) for a, b in graph]
    if graph == "path":
        return [(j, j + 1) for j in range(m - 1)]
    if graph == "ring":
        return [(j, (j + 1) % m) for j in range(m)] if m > 2 else [(j, j + 1) for j in range(m - 1)]
    if graph == "complete":
        return [(a, b) for a in range(m) for b in range(a + 1, m)]
    raise ValueError(f"graph {graph!r}: expected an explicit edge list in scenario.json")


@dataclasses.dataclass(frozen=True)
class RunFiles:
    """A run folder read independently: the timeline, the scenario as run, what the summary claims."""

    timeline: Timeline
    doc: dict
    stop: dict | None
    eps: float
    two_r: float
    ts: float
    duration: float
    laplacian: scipy.sparse.csr_matrix
    sigma: Array
    groups: list[str]

    @property
    def completed(self) -> bool:
        return self.stop is None


def read_run(folder: str | Path) -> RunFiles:
    folder = Path(folder)
    doc = json.loads((folder / "scenario.json").read_text())
    stop = json.loads((folder / "summary.json").read_text())["stop"]  # the claim to verify, nothing else
    params = {**TABLE1, **doc.get("params", {})}
    timeline = read_timeline(folder / "timeline.csv")
    rows, cols, sigma, names, offset = [], [], [], [], 0
    for g in doc["groups"]:
        m = len(g["formation"])
        for a, b in _edges(g["graph"], m):
            rows += [offset + a, offset + b]
            cols += [offset + b, offset + a]
        sigma += g["formation"]
        names += [f"{g['name']}/{j}" for j in range(m)]
        offset += m
    assert names == timeline.ids, "the timeline's robots are the scenario's, in its order"
    n = offset
    adj = scipy.sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    adj.data[:] = 1.0  # an edge listed twice is one edge
    lap = scipy.sparse.diags(np.asarray(adj.sum(axis=1)).ravel()) - adj
    return RunFiles(
        timeline=timeline, doc=doc, stop=stop, eps=params["epsilon"], two_r=2 * params["robot_radius"],
        ts=params["control_period"], duration=doc["duration"], laplacian=lap.tocsr(),
        sigma=np.array(sigma, dtype=np.float64).reshape(n, 2), groups=[g["name"] for g in doc["groups"]],
    )  # fmt: skip


def mixup_entries(run: RunFiles, z: Array) -> Array:
    """|L'(z - sigma)| for states z (K, N, 2) -> (K, N): the inf-norm per robot, m."""
    k, n, _ = z.shape
    x = (z - run.sigma[None]).transpose(1, 0, 2).reshape(n, 2 * k)
    entries = np.asarray(run.laplacian @ x).reshape(n, k, 2).transpose(1, 0, 2)
    return np.abs(entries).max(axis=2)


def closest_pairs(z: Array) -> tuple[Array, npt.NDArray[np.int64]]:
    """Per state (K, N, 2): the smallest distance between two robots and that pair, from positions."""
    dist = np.empty(z.shape[0])
    pair = np.empty((z.shape[0], 2), dtype=np.int64)
    for k, zk in enumerate(z):
        d, j = scipy.spatial.cKDTree(zk).query(zk, k=2)
        i = int(np.argmin(d[:, 1]))
        dist[k], pair[k] = d[i, 1], sorted((i, int(j[i, 1])))
    return dist, pair


def zoh_next(z: Array, v: Array, u: Array, ts: float) -> tuple[Array, Array]:
    """z' = z + Ts v + Ts^2/2 u, v' = v + Ts u (the held input, integrated exactly)."""
    return z + ts * v + 0.5 * ts * ts * u, v + ts * u


def states(run: RunFiles) -> tuple[Array, Array]:
    """Every state of a ZOH run: the timeline's rows and, after the last row, the state its input leads to."""
    tl = run.timeline
    z_last, v_last = zoh_next(tl.z[-1], tl.v[-1], tl.u[-1], run.ts)
    return np.concatenate([tl.z, z_last[None]]), np.concatenate([tl.v, v_last[None]])


def tracking_holds(
    t: Array, z: Array, z_d: Array, *, settle_time: float, tolerance: float
) -> tuple[bool, float, float]:
    """(8) by an absolute tolerance: every robot within ``tolerance`` (m) of its desired position at every
    state of the last ``settle_time`` seconds; (holds, the farthest robot's distance over that window, m,
    the first time from which every robot stays within the tolerance to the end, s, or nan)."""
    far = np.linalg.norm(z - z_d, axis=2).max(axis=1)
    window = t >= t[-1] - settle_time - 1e-9
    beyond = np.flatnonzero(far > tolerance)
    if beyond.size and beyond[-1] == len(t) - 1:
        settled = float("nan")
    else:
        settled = float(t[beyond[-1] + 1 if beyond.size else 0])
    return bool(far[window].max() <= tolerance), float(far[window].max()), settled


def parabola_breaks(run: RunFiles, z: Array, v: Array, u: Array, samples: int = 400):
    """Along z + tau v + tau^2/2 u, tau in [0, Ts]: the first tau where a barrier breaks, what, and who.

    Returns (tau, "formation" | "collision", robot indices worst first) or None if the period keeps
    both barriers.
    """
    for tau in np.linspace(0.0, run.ts, samples + 1)[1:]:
        zt = z + tau * v + 0.5 * tau * tau * u
        entries = mixup_entries(run, zt[None])[0]
        over = np.flatnonzero(entries >= run.eps)
        if over.size:
            return float(tau), "formation", over[np.argsort(-entries[over])].tolist()
        d, pair = closest_pairs(zt[None])
        if d[0] <= run.two_r:
            return float(tau), "collision", pair[0].tolist()
    return None


def cone_active(z: Array, v: Array, group_of: npt.NDArray[np.int64], safe: float, sense: float) -> npt.NDArray:
    """Cross-group pairs (P, 2) within R_sense whose relative velocity points into the R_safe cone
    (alpha < beta, beta = arcsin(R_safe / L) or pi/2 inside R_safe) and is not at rest (> 1e-5 m/s)."""
    pairs = scipy.spatial.cKDTree(z).query_pairs(sense, output_type="ndarray").reshape(-1, 2)
    pairs = pairs[group_of[pairs[:, 0]] != group_of[pairs[:, 1]]]
    if not len(pairs):
        return pairs
    out = []
    for a, b in ((pairs[:, 0], pairs[:, 1]), (pairs[:, 1], pairs[:, 0])):  # each robot's own view of the pair
        d = z[b] - z[a]
        rel = v[a] - v[b]
        dist, speed = np.hypot(d[:, 0], d[:, 1]), np.hypot(rel[:, 0], rel[:, 1])
        cos = np.sum(d * rel, axis=1) / np.where(dist * speed > 0, dist * speed, 1.0)
        alpha = np.arccos(np.clip(cos, -1.0, 1.0))
        beta = np.where(dist >= safe, np.arcsin(np.clip(safe / np.maximum(dist, 1e-300), 0.0, 1.0)), np.pi / 2)
        out.append((alpha < beta) & (speed > 1e-5))
    return pairs[out[0] | out[1]]


def same_group_within(z: Array, group_of: npt.NDArray[np.int64], radius: float) -> npt.NDArray:
    pairs = scipy.spatial.cKDTree(z).query_pairs(radius, output_type="ndarray").reshape(-1, 2)
    return pairs[group_of[pairs[:, 0]] == group_of[pairs[:, 1]]]


def group_index(run: RunFiles) -> npt.NDArray[np.int64]:
    return np.array([run.groups.index(g) for g in run.timeline.group], dtype=np.int64)
