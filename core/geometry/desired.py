"""The desired trajectory z^d(t) = zbar^d(t) + sigma(t) of every robot (eq. 4, with the storyboard's sigma(t))."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.geometry.storyboard import Formation
from core.model.scenario import Scenario, Swarm


class DesiredTrajectory:
    """z^d(t), v^d(t), u^d(t) of every robot: zbar_i^d(t) + sigma_ij(t) (eq. 4, with the storyboard's sigma(t)).

    v^d = vbar^d + sigmadot and u^d = ubar^d + sigmaddot; without a morph under way (always, for a
    format-1 scenario) they are the path's alone, computed exactly as before the storyboard.

    Args:
        scenario: the groups, their paths and keys.
        swarm: the flattened robots.
        formation: the scenario's ``core.geometry.storyboard.Formation``, when built already.
    """

    def __init__(self, scenario: Scenario, swarm: Swarm, formation=None) -> None:
        self._paths = [g.path for g in scenario.groups]
        self._swarm = swarm
        self.formation = formation if formation is not None else Formation(scenario, swarm)
        self._last: tuple[object, tuple] | None = None
        self._moving = not all(p.is_static_everywhere() for p in self._paths)

    def __call__(self, t: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Desired position, velocity and acceleration of every robot at t, each (N, 2)."""
        # Step paths are constant between waypoint times, sigma between morphs: key the cache on where t falls.
        formation = self.formation
        morphing = not formation.static and formation.moving(t)
        if self._moving or morphing:
            key: object = t
        else:
            key = tuple(int(np.searchsorted(p.times, t, side="right")) for p in self._paths)
            if not formation.static:
                key = (key, formation.phase(t))
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        result = self._evaluate(t, morphing)
        self._last = (key, result)
        return result

    def _evaluate(self, t: float, morphing: bool):
        per_group = [p.evaluate(t) for p in self._paths]
        zbar = np.array([g[0] for g in per_group]).reshape(-1, 2)
        vbar = np.array([g[1] for g in per_group]).reshape(-1, 2)
        ubar = np.array([g[2] for g in per_group]).reshape(-1, 2)
        of = self._swarm.group_of
        sigma, sigma_dot, sigma_ddot = self.formation(t)
        if not morphing:
            return zbar[of] + sigma, vbar[of], ubar[of]
        return zbar[of] + sigma, vbar[of] + sigma_dot, ubar[of] + sigma_ddot
