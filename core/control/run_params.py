"""The parameters of a batch's runs laid out for its arithmetic (``core.control.batch``): each run's own
numbers per robot row or per pair, so that an elementwise operation gives each run the bits it gets alone."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.model.params import Params

IndexArray = npt.NDArray[np.int64]


class RunParams:
    """The alive runs' parameters laid out for the batch's arithmetic.

    When every run has the same ``Params`` (a robustness study), each attribute is that number and
    ``uniform`` the Params (the law runs as alone). Otherwise each is an array of the runs' own numbers:
    ``*_row`` (K n,) per robot row (``*_col``: (K n, 1), to scale (K n, 2) arrays), the others (K,) per
    run, read per pair with ``at``. Every element is computed from its run's Params as the alone run
    computes the number, so an elementwise operation gives each run the bits it gets alone.

    Args:
        params: each alive run's parameters, in batch order.
        n: robots a run.
    """

    def __init__(self, params: list[Params], n: int) -> None:
        self.n = n
        first = params[0] if params else Params()
        self.uniform: Params | None = first if all(p == first for p in params) else None

        def each(f):
            if self.uniform is not None:
                return f(first)
            return np.array([f(p) for p in params], dtype=np.float64)

        def col(f):
            x = each(f)
            return x if self.uniform is not None else np.repeat(x, n)[:, None]

        self.collision_distance = each(lambda p: p.collision_distance)
        # (K,) per run whether or not the runs share their parameters (the batch's screen, a run at a time)
        self.collision_distance_run = np.array([p.collision_distance for p in params], dtype=np.float64)
        self.epsilon_run = np.array([p.epsilon for p in params], dtype=np.float64)
        self.safe_radius = each(lambda p: p.safe_radius)
        self.sense_radius = each(lambda p: p.sense_radius)
        self.reach = each(lambda p: max(p.safe_radius, p.collision_distance))
        self.safe_sq = each(lambda p: p.safe_radius**2)
        self.sense_sq = each(lambda p: p.sense_radius**2)
        self.two_r_sq = each(lambda p: (2.0 * p.robot_radius) ** 2)
        self.c2z = each(lambda p: p.c2z)
        self.c2v = each(lambda p: p.c2v)
        self.epsilon_col = col(lambda p: p.epsilon)
        self.epsilon_row = self.epsilon_col if self.uniform is not None else self.epsilon_col[:, 0]
        self.c1z_col = col(lambda p: p.c1z)
        self.c1v_col = col(lambda p: p.c1v)
        self.c3z_col = col(lambda p: p.c3z)
        self.c3v_col = col(lambda p: p.c3v)

    def at(self, per_run, robots: IndexArray):
        """A per-run value at the pairs (or robots) given by their batch robot indices (a number as it is)."""
        return per_run if self.uniform is not None else per_run[robots // self.n]
