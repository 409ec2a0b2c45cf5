"""Checks of each group's graph before the run: a graph too stiff for the control period, and edges a
later picture stretches.

Stiffness. Near its formation the crossing controller of a group is linear (Dsc(D) ~ D, the collision
terms zero where A4 holds): with e = z - z^d,

    e'' = -(c1z pi / (2 eps)) L^2 e - c1v L e' - c3z e - c3v e'      (eq. 57 linearised; L 1 = 0)

so each eigenvector of the group's Laplacian L' (eigenvalue lam) is a mode e'' = -a e - b e' with
a = c1z pi lam^2 / (2 eps) + c3z and b = c1v lam + c3v. Held over a control period Ts (ZOH) the mode
advances by the exact one-period map of the double integrator,

    [e, e'] <- [[1 - a Ts^2/2, Ts - b Ts^2/2], [-a Ts, 1 - b Ts]] [e, e'],

which is stable iff b Ts < 2 and b > a Ts / 2 (Jury's conditions). The first fails for a large lam: the
formation velocity term c1v L v, applied at Ts, overshoots. A graph whose largest eigenvalue breaks
it (a robot joined to many: lam_max >= degree + 1) makes any disturbance grow by the map's spectral
radius rho > 1 per period until the mix-up reaches eps: a formation barrier stop, within seconds of
the first move. RK4 sub-steps (the fine mode) integrate the same linear mode with the classical
Runge-Kutta map of step Ts / substeps instead. Both conditions are monotone or concave in lam, so
lam = 0 (the group's mean, tracking alone) and lam_max decide. ``bench/stiffness.py`` calibrates the
prediction on runs.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.sparse.linalg

from core.checks.flag import Flag
from core.model import graphs
from core.model.params import Params
from core.model.scenario import Group, Scenario
from core.results.words import at_time

Array = npt.NDArray[np.float64]

DENSE_EIGEN = 400
"""Groups up to this size get the Laplacian's spectrum from a dense solver; larger ones from Lanczos."""
LANCZOS_ITERATIONS = 3_000
"""Lanczos restarts at most (each costs a few sparse products with L': a bounded cost at 50,000 robots)."""
NAMED_ROBOTS = 6
"""Robots the stiffness flag names at most (those where the unstable mode lives, highest degree first)."""
ROUNDING_M = 3e-16
"""m: where an unstable formation mode starts in the simulation when nothing else disturbs it (rounding of
positions of a few metres); calibrated by ``bench/stiffness.py``: with it the stop times of its runs are
predicted within 8 % (median 4 %), and the growth per period within 0.3 %."""
DISTURBANCE_M = 1e-3
"""m: the disturbance the flag counts the time from for real robots (a millimetre of placement or sensing)."""
STRETCH_FACTOR = 3.0
"""An edge more than this times its length in the group's first shape counts as stretched by a picture."""


def mode_map(a: float, b: float, ts: float, method: str = "zoh", substeps: int = 1) -> Array:
    """(2, 2) one control period's map of the linear mode e'' = -a e - b e' (ZOH, or RK4 sub-steps)."""
    if method == "zoh":
        return np.array([[1.0 - 0.5 * a * ts * ts, ts - 0.5 * b * ts * ts], [-a * ts, 1.0 - b * ts]])
    h = ts / substeps
    x = h * np.array([[0.0, 1.0], [-a, -b]])
    x2 = x @ x
    step = np.eye(2) + x + x2 / 2 + x2 @ x / 6 + x2 @ x2 / 24
    return np.linalg.matrix_power(step, substeps)


def growth(lam: float, params: Params, method: str = "zoh", substeps: int = 1) -> float:
    """The spectral radius of one period's map of the formation mode of Laplacian eigenvalue ``lam``:
    how much a disturbance of that shape grows (> 1) or shrinks per control period."""
    p = params
    a = p.c1z * np.pi / (2.0 * p.epsilon) * lam * lam + p.c3z
    b = p.c1v * lam + p.c3v
    return float(np.abs(np.linalg.eigvals(mode_map(a, b, p.control_period, method, substeps))).max())


def largest_mode(group: Group) -> tuple[float, Array]:
    """The largest eigenvalue of the group's Laplacian L' and its eigenvector ((m,), unit norm).

    Dense for small groups; Lanczos for large ones, its work bounded (a long path's top eigenvalues
    cluster near 4 and converge slowly): without convergence, the upper bound max over edges of
    d_u + d_v (Anderson and Morley) and the robot of largest degree stand in.
    """
    m = group.size
    if m < 2 or not len(group.edges):
        return 0.0, np.zeros(m)
    lap = graphs.laplacian(m, group.edges).astype(np.float64)
    if m <= DENSE_EIGEN:
        values, vectors = np.linalg.eigh(lap.toarray())
        return float(values[-1]), vectors[:, -1]
    try:
        values, vectors = scipy.sparse.linalg.eigsh(lap, k=1, which="LA", tol=1e-4, maxiter=LANCZOS_ITERATIONS)
        return float(values[0]), vectors[:, 0]
    except scipy.sparse.linalg.ArpackNoConvergence:
        low, high = eigenvalue_bounds(group)
        degree = np.bincount(group.edges.ravel(), minlength=m)
        vector = np.zeros(m)
        vector[int(np.argmax(degree))] = 1.0
        return high, vector


def eigenvalue_bounds(group: Group) -> tuple[float, float]:
    """(lower, upper) bounds of the largest Laplacian eigenvalue from the degrees alone: d_max + 1 and
    the largest d_u + d_v over the edges (Anderson and Morley, 1985); (0, 0) without edges."""
    if not len(group.edges):
        return 0.0, 0.0
    degree = np.bincount(group.edges.ravel(), minlength=group.size)
    return float(degree.max() + 1), float((degree[group.edges[:, 0]] + degree[group.edges[:, 1]]).max())


def stable_bound(params: Params, lam_max: float, method: str = "zoh", substeps: int = 1) -> float:
    """The largest Laplacian eigenvalue at which the formation modes stay stable (bisection), or
    ``lam_max`` when they are stable up to it."""
    lo, hi = 0.0, lam_max
    if growth(hi, params, method, substeps) <= 1.0:
        return lam_max
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if growth(mid, params, method, substeps) <= 1.0 else (lo, mid)
    return lo


def time_to_eps(rho: float, params: Params, start: float) -> float:
    """s: how long a formation disturbance of ``start`` m growing x``rho`` per period takes to reach eps."""
    if rho <= 1.0:
        return float("inf")
    return params.control_period * max(np.log(params.epsilon / start), 0.0) / np.log(rho)


def check_stiffness(scenario: Scenario) -> list[Flag]:
    """A group whose graph makes the sampled formation loop unstable: a formation barrier stop is
    predicted (the crossing controller only; ORCA has no formation term)."""
    if scenario.controller != "crossing":
        return []
    p = scenario.params
    method, substeps = scenario.integration.method, scenario.integration.substeps
    mode = "ZOH" if method == "zoh" else f"RK4 x{substeps}"
    flags = []
    for g in scenario.groups:
        # The degrees bound the spectrum: most graphs (path, ring, mesh) are stable at their upper
        # bound, and no eigenvalue need be computed.
        _, high = eigenvalue_bounds(g)
        if max(growth(high, p, method, substeps), growth(0.0, p, method, substeps)) <= 1.0:
            continue
        lam, vector = largest_mode(g)
        rho = max(growth(lam, p, method, substeps), growth(0.0, p, method, substeps))
        if rho > 1.0:
            degree = np.bincount(g.edges.ravel(), minlength=g.size) if len(g.edges) else np.zeros(g.size, int)
            where = np.flatnonzero(np.abs(vector) >= 0.5 * np.abs(vector).max()) if vector.size else np.zeros(0, int)
            where = where[np.argsort(-degree[where], kind="stable")][:NAMED_ROBOTS]
            named = ", ".join(f"{g.name}/{j} (degree {degree[j]})" for j in where)
            bound = stable_bound(p, lam, method, substeps)
            real, simulated = (time_to_eps(rho, p, start) for start in (DISTURBANCE_M, ROUNDING_M))
            flags.append(
                Flag(
                    "stiffness",
                    0.0,
                    0.0,
                    tuple(f"{g.name}/{j}" for j in where),
                    f"group {g.name!r}: its graph is too stiff for Ts = {p.control_period:g} s ({mode}): the "
                    f"largest eigenvalue of its Laplacian is {lam:.3g} (robots {named}), so a disturbance of the "
                    f"formation grows x{rho:.4g} per control period: a {1000 * DISTURBANCE_M:g} mm disturbance "
                    f"reaches the formation barrier (eps = {p.epsilon:g} m) in {real:.3g} s, and a simulated run, "
                    f"whose only disturbance is rounding, stops there about {simulated:.3g} s after the group first "
                    f"moves. Stable up to an eigenvalue of "
                    f"{bound:.3g} with these gains (c1v = {p.c1v:g}): a graph of lower degree (mesh, path or ring), "
                    "a shorter control period, or a smaller c1v",
                    float(rho),
                    first_robots=tuple(f"{g.name}/{j}" for j in where[:1]),
                )
            )
    return flags


def check_stretch(scenario: Scenario) -> list[Flag]:
    """Warning: a later picture stretches graph edges to STRETCH_FACTOR times their length in the group's
    first shape. The graph is fixed for a group's whole program (it was made for the first shape), so
    its robots must keep talking across the new picture."""
    from core.geometry.storyboard import composed_offsets

    flags = []
    for g in scenario.groups:
        if len(g.keys) < 2 or not len(g.edges):
            continue
        offsets = composed_offsets(g)
        a, b = g.edges[:, 0], g.edges[:, 1]
        first = np.linalg.norm(offsets[0][a] - offsets[0][b], axis=1)
        for k in range(1, len(offsets)):
            length = np.linalg.norm(offsets[k][a] - offsets[k][b], axis=1)
            ratio = length / np.maximum(first, 1e-12)
            stretched = np.flatnonzero(ratio > STRETCH_FACTOR)
            if not stretched.size:
                continue
            e = int(stretched[np.argmax(ratio[stretched])])
            robots = np.unique(g.edges[stretched])
            flags.append(
                Flag(
                    "graph",
                    g.keys[k].time,
                    g.keys[k].time,
                    tuple(f"{g.name}/{j}" for j in robots),
                    f"group {g.name!r}: in shape {k} ({at_time(g.keys[k].time)}) {stretched.size} of its "
                    f"{len(g.edges)} graph edges are more than {STRETCH_FACTOR:g} x as long as in its first shape "
                    f"(the most: {g.name}/{a[e]} - {g.name}/{b[e]}, {first[e]:.3g} m -> {length[e]:.3g} m); the graph "
                    "is fixed for the program, so these robots keep communicating across the picture",
                    float(ratio[e]),
                    severity="warning",
                    first_robots=(f"{g.name}/{a[e]}", f"{g.name}/{b[e]}"),
                )
            )
    return flags
