"""Live plots like the paper's Figs. 7/11/13: mix-up index per group with the eps line, minimum
distance with the 2r line, tracking error."""

from __future__ import annotations

import time
import weakref

import numpy as np
import viser
import viser.uplot as uplot

from app.designer import framing
from app.designer.panels.base import Panel
from app.designer.scene import group_color

MAX_POINTS = 1500
PADDING = (14, 14, 0, 0)
"""px around each plot's drawing area (top, right, bottom, left): room for the top tick's number (uPlot's
automatic top padding cut it in half) and for the last x tick's."""
REFRESH_S = 0.25
RUN_VIEW_WIDTH = framing.RUN_PANEL_PX
"""px: the left-docked panel that holds the flags and the plots."""
_RUN_VIEWS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def run_view(server: viser.ViserServer):
    """The "Run" tab of a panel docked on the left, made once per server: the flags and the plots
    live there, beside the stage and in sight, not below the editing tabs of the main panel."""
    tab = _RUN_VIEWS.get(server)
    if tab is None:
        panel = server.gui.add_panel()
        tab = panel.add_tab("Run", viser.Icon.CHART_LINE)
        panel.dock_left()
        panel.set_width(RUN_VIEW_WIDTH)
        _RUN_VIEWS[server] = tab
    return tab


def _pad(values: np.ndarray, length: int) -> np.ndarray:
    """values padded with NaN (not computed yet) to length along the first axis, or cut to it."""
    if len(values) >= length:
        return values[:length]
    pad = np.full((length - len(values), *values.shape[1:]), np.nan)
    return np.concatenate([values.astype(float), pad])


def stop_sample(stop, names: tuple[str, ...]) -> tuple[float, int | None, float, float] | None:
    """The between-samples value a barrier stop quotes, as a point for the plots.

    The stop's message says where the motion inside the last period crossed the barrier (the mix-up
    reaching 0.108 m between two samples that are both below it): the sampled curves alone would
    peak lower. Returns (t, group index or None, mix-up at the stop or nan, distance at the stop or
    nan), or None when the run did not stop at a barrier with a finite value.
    """
    if stop is None or stop.reason != "barrier" or not np.isfinite(stop.value):
        return None
    if stop.condition == "formation":
        group = stop.robots[0].rsplit("/", 1)[0] if stop.robots else ""
        return float(stop.t), names.index(group) if group in names else None, float(stop.value), np.nan
    if stop.condition == "collision":
        return float(stop.t), None, np.nan, float(stop.value)
    return None


def _with_stop(t, mix, dist, track, stop, names):
    """The series with the stop's between-samples point inserted at its time (other series hold)."""
    point = stop_sample(stop, names)
    if point is None or not len(t):
        return t, mix, dist, track, None
    at_t, group, m, d = point
    k = int(np.searchsorted(t, at_t, side="right"))
    before = max(k - 1, 0)
    row = mix[before].astype(float).copy()
    if group is not None:
        row[group] = m
    mix = np.insert(mix.astype(float), k, row, axis=0)
    dist = np.insert(dist.astype(float), k, d if np.isfinite(d) else dist[before])
    track = np.insert(track.astype(float), k, track[before])
    return np.insert(t.astype(float), k, at_t), mix, dist, track, k


def _series(history, n_groups: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The run's series, or empty ones while the run is of the program before an edit (another
    group count: its player is loaded after the edit's revision is drawn)."""
    if history.n_groups != n_groups:
        return np.zeros(0), np.zeros((0, n_groups)), np.zeros(0), np.zeros(0)
    return history.series(n_groups)


def _thin(t: np.ndarray) -> np.ndarray:
    return np.unique(np.linspace(0, len(t) - 1, MAX_POINTS).astype(int)) if len(t) > MAX_POINTS else np.arange(len(t))


class PlotsPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        self._plots: dict[str, object] = {}
        self._last = 0.0
        self._groups: tuple = ()
        self._orca = False
        with run_view(server):
            self.folder = server.gui.add_folder("Plots")
        self.refresh("scenario")

    def _build(self) -> None:
        """Make the plots again: every one when the ORCA comparison changed (or none is made yet), else only
        the mix-up plot (one series per group: a group added, removed or renamed), in its place.
        The page builds a plot anew from nothing, a few tens of ms each on this machine."""
        scenario = self.session.document.scenario
        orca = self.session.compare_orca
        every = not self._plots or orca != self._orca
        order = None if every else self._plots["mixup"].order
        for name, handle in list(self._plots.items()):
            if every or name == "mixup":
                handle.remove()
                del self._plots[name]
        x = {"x": uplot.Scale(time=False, auto=True)}
        t0 = np.zeros(1)
        names = [g.name for g in scenario.groups]
        colors = [group_color(scenario, gi) for gi in range(len(scenario.groups))]
        groups = [uplot.Series(label=n, stroke=c, width=2) for n, c in zip(names, colors, strict=True)]
        ghost = (uplot.Series(label="ORCA", stroke="#888888", dash=(2, 3), width=2),) if orca else ()
        # ORCA's mix-up is several times the proposed controller's (the paper's Fig. 9: about five):
        # on one axis the crossing's curves would lie flat along the bottom, so ORCA gets its own.
        mix_ghost = tuple(uplot.Series(**{**g, "scale": "orca"}) for g in ghost)
        mix_scales = {**x, "m": uplot.Scale(auto=True), **({"orca": uplot.Scale(auto=True)} if orca else {})}
        # the groups' series are on scale "m": the y axis must be too (uPlot's default one is on "y", which no
        # series uses, and draws no numbers)
        mix_axes = (
            (uplot.Axis(), uplot.Axis(scale="m", label="proposed, eps (m)"),
             uplot.Axis(scale="orca", side=1, label="ORCA (m)", stroke="#888888", grid={"show": False}))
            if orca else (uplot.Axis(), uplot.Axis(scale="m"))
        )  # fmt: skip
        groups_m = [uplot.Series(**{**g, "scale": "m"}) for g in groups]
        with self.folder:
            self._plots["mixup"] = self.server.gui.add_uplot(
                (t0, *[t0 for _ in names], t0, *[t0 for _ in ghost]),
                (uplot.Series(label="t (s)"), *groups_m,
                 uplot.Series(label="eps", stroke="red", dash=(6, 4), width=1, scale="m"), *mix_ghost),
                title="mix-up index (m)" + (": ORCA on the right-hand axis" if orca else ""),
                scales=mix_scales, axes=mix_axes, aspect=2.2, padding=PADDING, order=order,
            )  # fmt: skip
            if not every:
                self._groups = tuple(names)
                return
            self._plots["distance"] = self.server.gui.add_uplot(
                (t0, t0, t0, *[t0 for _ in ghost]),
                (uplot.Series(label="t (s)"), uplot.Series(label="min distance", stroke="#1f77b4", width=2),
                 uplot.Series(label="2r", stroke="red", dash=(6, 4), width=1), *ghost),
                title="minimum distance (m)", scales=x, aspect=2.2, padding=PADDING,
            )  # fmt: skip
            self._plots["tracking"] = self.server.gui.add_uplot(
                (t0, t0, *[t0 for _ in ghost]),
                (uplot.Series(label="t (s)"), uplot.Series(label="||z - z^d|| (m)", stroke="#2ca02c", width=2), *ghost),
                title="tracking error (m)", scales=x, aspect=2.2, padding=PADDING,
            )  # fmt: skip
        self._groups = tuple(names)
        self._orca = orca

    def refresh(self, kind: str) -> None:
        snap = self.session.showing
        scenario = snap.document.scenario
        names = tuple(g.name for g in scenario.groups)
        if kind == "scenario" and (names != self._groups or snap.compare_orca != self._orca) or not self._plots:
            self._build()
        now = time.monotonic()
        if kind == "frame" and now - self._last < REFRESH_S and self.session.player.status == "playing":
            return  # (once the run has ended, its last frames are drawn: no later refresh may come)
        self._last = now
        t, mix, dist, track = _series(snap.frames, len(names))
        ghost = _series(snap.ghosts, len(names)) if self._orca and snap.ghosts is not None else None
        if ghost is not None and len(ghost[0]) > len(t):  # one time axis for both (same Ts)
            t, mix, dist, track = (
                ghost[0],
                _pad(mix, len(ghost[0])),
                _pad(dist, len(ghost[0])),
                _pad(track, len(ghost[0])),
            )
        if not len(t):  # nothing computed: the x axis spans the program on stage (New program: its 120 s), not
            # the last run's (uPlot keeps a range of one sample); no curve is drawn
            t = np.array([0.0, float(scenario.duration)])
            mix, dist, track = np.full((2, len(self._groups)), np.nan), np.full(2, np.nan), np.full(2, np.nan)
        run = self.session.player.run
        t, mix, dist, track, inserted = _with_stop(
            t, mix, dist, track, run.stop if run is not None else None, self._groups
        )
        if ghost is not None and inserted is not None:  # the ghost has no sample at the stop's time
            ghost = tuple(np.insert(np.asarray(g, dtype=float), min(inserted, len(g)), np.nan, axis=0) for g in ghost)
        length = len(t)
        keep = _thin(t)
        if inserted is not None:  # never thinned away
            keep = np.union1d(keep, [inserted])
        t, mix, dist, track = t[keep], mix[keep], dist[keep], track[keep]
        extra: dict[str, tuple] = {"mixup": (), "distance": (), "tracking": ()}
        if ghost is not None:
            g_mix = ghost[1].max(axis=1) if ghost[1].size else np.zeros(len(ghost[0]))
            extra = {
                "mixup": (_pad(g_mix, length)[keep],),
                "distance": (_pad(ghost[2], length)[keep],),
                "tracking": (_pad(ghost[3], length)[keep],),
            }
        p = scenario.params
        with self.server.atomic():
            self._plots["mixup"].data = (
                t,
                *[mix[:, i] for i in range(mix.shape[1])],
                np.full_like(t, p.epsilon),
                *extra["mixup"],
            )
            finite = np.where(np.isfinite(dist), dist, np.nan)
            self._plots["distance"].data = (t, finite, np.full_like(t, p.collision_distance), *extra["distance"])
            self._plots["tracking"].data = (t, track, *extra["tracking"])
