"""A report a team can read before the show: one HTML page with the scenario summary, the paper's
three figures, a top view of every robot's path, the storyboard (each group's pictures, as planned
and as the robots made them), the flags and the limits check (matplotlib)."""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path

import numpy as np

from core.checks.summary import outcome
from core.control.terms import formation
from core.files.atomic import atomic_write_text
from core.files.exporters.base import Exporter
from core.files.run_folder import RunFolder
from core.geometry.neighbors import nearest_pair
from core.model.scenario import Swarm

REPORT_FORMAT = "massgame.report/1"


def curves(run: RunFolder) -> dict[str, np.ndarray]:
    """The three curves of Figs. 7/11/13, recomputed from the timeline's positions, block by block."""
    from core.geometry.storyboard import Formation

    swarm = Swarm.from_scenario(run.scenario)
    sigma_of = Formation(run.scenario, swarm)  # sigma(t): the storyboard's pictures, or the one formation
    mix, distance, tracking = [], [], []
    for block in run.blocks():
        for t, z, z_d in zip(block.t, block.z, block.z_d, strict=True):
            mix.append(np.abs(formation.mixup(swarm.laplacian, z, sigma_of(float(t))[0])).max(axis=1))
            distance.append(nearest_pair(z)[0])
            tracking.append(np.sqrt(np.sum((z - z_d) ** 2)))
    mix_a = np.array(mix).reshape(len(mix), swarm.n_robots)
    per_group = np.zeros((len(mix), len(swarm.group_names)))
    for g in range(len(swarm.group_names)):
        members = swarm.group_of == g
        per_group[:, g] = mix_a[:, members].max(axis=1) if members.any() else 0.0
    return {"mixup": per_group, "distance": np.array(distance), "tracking": np.array(tracking)}


PATH_POINTS = 2_000
"""A robot's path is drawn through at most this many of its positions (evenly spaced steps)."""


def _figure_png(draw) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 3.4), dpi=110)
    draw(ax)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def figures(run: RunFolder) -> dict[str, str]:
    """Base64 PNGs keyed mixup, distance, tracking, paths."""
    c = curves(run)
    t = np.array([x for b in run.blocks() for x in b.t]) if len(c["distance"]) else np.zeros(0)
    p = run.scenario.params
    colors = {g.name: g.color or None for g in run.scenario.groups}
    names = [g.name for g in run.scenario.groups]

    def mixup(ax):
        for i, name in enumerate(names):
            ax.plot(t, c["mixup"][:, i], label=name, color=colors[name])
        ax.axhline(p.epsilon, color="red", linestyle="--", label="eps")
        ax.set(xlabel="t (s)", ylabel="mix-up index (m)", title="Formation mix-up per group, condition (6)")
        ax.legend(fontsize=7, ncol=4)

    def distance(ax):
        ax.plot(t, c["distance"], label="min distance")
        ax.axhline(p.collision_distance, color="red", linestyle="--", label="2r")
        ax.set(xlabel="t (s)", ylabel="m", title="Minimum distance between robots, condition (7)")
        ax.legend(fontsize=7)

    def tracking(ax):
        ax.semilogy(t, np.maximum(c["tracking"], 1e-12))
        ax.set(xlabel="t (s)", ylabel="sqrt(sum ||z - z^d||^2) (m)", title="Tracking error, condition (8)")

    def paths(ax):
        every = max(1, run.n_steps // PATH_POINTS)
        labelled: set[str] = set()
        for batch in run.robot_batches():
            for j, i in enumerate(batch.robots):
                name = run.groups[i]
                label = None if name in labelled else name
                labelled.add(name)
                ax.plot(batch.z[::every, j, 0], batch.z[::every, j, 1], color=colors[name], lw=0.7, label=label)
                ax.scatter(batch.z[:1, j, 0], batch.z[:1, j, 1], color=colors[name], s=6, marker="o")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set(xlabel="x (m)", ylabel="y (m)", title="Top view: every robot's path (dots: start)")
        ax.legend(fontsize=7, ncol=4)

    return {
        name: _figure_png(draw)
        for name, draw in (("mixup", mixup), ("distance", distance), ("tracking", tracking), ("paths", paths))
    }


def shape_words(spec: dict, size: int) -> str:
    """A storyboard key's shape in a few words: ``template circle 1.2 m``, ``text 'MASS'``, ``24 points``."""
    if "template" in spec:
        t = spec["template"]
        return f"template {t.get('kind', '?')} {t.get('spacing', '?')} m"
    if "text" in spec:
        return f"text {spec['text'].get('text', '')!r}"
    if "captured" in spec:
        return f"{size} captured positions"
    return f"{size} points"


def storyboard_rows(run: RunFolder) -> list[list[str]]:
    """One row per key of every group that has a storyboard: group, key, shape, reached at, morph."""
    rows = []
    for g in run.scenario.groups:
        if len(g.keys) <= 1:
            continue
        for k, key in enumerate(g.keys):
            rows.append([g.name, str(k), shape_words(key.spec, g.size), f"{key.time:g}", f"{key.morph:g}"])
    return rows


def pictures_png(run: RunFolder) -> str | None:
    """Small multiples of the storyboard: a row per group with keys, a column per key.

    Each panel draws the picture as the robots made it (dots: the recorded positions at the last
    state before the next morph starts, or at the end of the run for the last picture: the moment
    the picture has had longest to form) and as planned (rings: the composed assignment's places,
    drawn about the robots' own centre, as "picture reached" judges a shape); the title says how far
    that centre still is from the picture's place (which is (8)'s business). Rings alone, at the
    place, when the run stopped before. None without a storyboard.
    """
    from core.geometry.storyboard import composed_offsets

    groups = [(gi, g) for gi, g in enumerate(run.scenario.groups) if len(g.keys) > 1]
    if not groups:
        return None
    swarm = Swarm.from_scenario(run.scenario)
    end = run.scenario.duration

    def shown(g, k: int) -> float:  # the last moment picture k holds: the next morph's start, or the end
        return g.keys[k + 1].time - g.keys[k + 1].morph if k + 1 < len(g.keys) else end

    times = sorted({shown(g, k) for _, g in groups for k in range(len(g.keys))})
    seen: dict[float, np.ndarray] = {}
    for block in run.blocks():  # one pass: the state at (or just before) every key time
        for t, z in zip(block.t, block.z, strict=True):
            for when in times:
                if t <= when + 1e-9:
                    seen[when] = np.array(z)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = max(len(g.keys) for _, g in groups)
    fig, axes = plt.subplots(len(groups), cols, figsize=(2.3 * cols, 2.3 * len(groups)), dpi=100, squeeze=False)
    for row, (gi, g) in enumerate(groups):
        members = slice(int(swarm.group_start[gi]), int(swarm.group_start[gi + 1]))
        places = composed_offsets(g)
        for k in range(cols):
            ax = axes[row][k]
            ax.set_xticks([])
            ax.set_yticks([])
            if k >= len(g.keys):
                ax.axis("off")
                continue
            key = g.keys[k]
            when = shown(g, k)
            planned = np.asarray(g.path.evaluate(when)[0]).reshape(2) + places[k]
            title = f"{g.name} {k}: {key.time:g} s, shown at {when:g} s"
            if when in seen:
                made = seen[when][members]
                # The picture's shape is judged about the group's centre; where the centre is, is (8)'s.
                off = float(np.linalg.norm(made.mean(axis=0) - planned.mean(axis=0)))
                planned = planned - planned.mean(axis=0) + made.mean(axis=0)
                ax.scatter(made[:, 0], made[:, 1], s=6, color=g.color or "C0")
                title += f"\ncentre {off:.2f} m from its place"
            ax.scatter(planned[:, 0], planned[:, 1], s=22, facecolors="none", edgecolors="0.55", linewidths=0.8)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_title(title, fontsize=7)
    fig.suptitle("Storyboard: each picture as the robots made it (dots) and as planned about their centre (rings)",
                 fontsize=8)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _table(rows: list[list[str]], head: list[str]) -> str:
    cells = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><tr>{cells}</tr>{body}</table>"


CLAIM = "What a run shows"
"""The phrase after which a preset's description states the outcome of its runs (``summary.outcome``)."""


def description_html(run: RunFolder, edited: bool | None = None) -> str:
    """The scenario's description, marked when it may not describe this run.

    A preset's description says what its runs show. After edits (``edited``, told by the designer,
    which knows where the program came from) or when the run's outcome is not the one the
    description states, the description is kept, since it says what the program was meant to be,
    and marked.
    """
    text = run.scenario.description
    if not text:
        return ""
    claims = CLAIM in text
    mismatch = claims and outcome(run.summary) not in text
    notes = []
    if edited:
        notes.append("the program has been edited since this description was written")
    if mismatch:
        notes.append(f"this run's outcome is not the one it states: {outcome(run.summary)}")
    mark = (
        f"<p class='bad'>Description marked edited: {html.escape('; '.join(notes))}.</p>" if notes else ""
    )
    return f"<p>{html.escape(text)}</p>{mark}"


def report_html(run: RunFolder, *, edited: bool | None = None, folder: str | None = None) -> str:
    """The report page.

    Args:
        run: the run folder.
        edited: the program was edited after its description was written (None: not known).
        folder: how to name where the run lives; None names the run folder's path (a designer
            export passes a sentence instead: its folder is temporary and gone once the report is sent).
    """
    s = run.summary
    c = s["conditions"]
    figs = figures(run)
    conditions = [
        ["(6) mix-up", f"{c['mixup']['worst']:.4g} m (eps {c['mixup']['bound']:g})", c["mixup"]["robot"], f"{c['mixup']['t']:g}", "yes" if c["mixup"]["holds"] else "NO"],
        ["(7) min distance", f"{c['min_distance']['worst']:.4g} m (2r {c['min_distance']['bound']:g})", " - ".join(c["min_distance"]["robots"]), f"{c['min_distance']['t']:g}", "yes" if c["min_distance"]["holds"] else "NO"],
        ["(8) tracking", f"{c['tracking']['peak']:.4g} m peak since t = {c['tracking']['since_t']:g} s -> {c['tracking']['final']:.4g} m", "", f"{s['t_end']:g}", "yes" if c["tracking"]["holds"] else "NO"],
    ]  # fmt: skip
    flags = [
        [
            f["check"],
            f"{f['t_start']:g}-{f['t_end']:g}",
            ", ".join(f["robots"][:6]) + (" ..." if len(f["robots"]) > 6 else ""),
            f["detail"],
        ]
        for f in s["flags"]
    ]
    limits = s.get("limits", {})
    limit_rows = [
        [name, "none" if v["limit"] is None else f"{v['limit']:g}", f"{v['worst']:.4g}", v["robot"], f"{v['t']:g}", "yes" if v["ok"] else "NO"]
        for name, v in limits.items() if isinstance(v, dict)
    ]  # fmt: skip
    where = f"Run folder: {run.path}" if folder is None else folder
    stop = f"<p class='bad'>Stopped: {html.escape(s['stop']['message'])}</p>" if s.get("stop") else ""
    imgs = "".join(f'<figure><img alt="{k}" src="data:image/png;base64,{v}"></figure>' for k, v in figs.items())
    keys = storyboard_rows(run)
    story = ""
    if keys:
        pictures = pictures_png(run)
        story = (f"<h2>Storyboard</h2>{_table(keys, ['group', 'shape', 'made from', 'reached at (s)', 'morph (s)'])}"
                 f'<figure><img alt="pictures" src="data:image/png;base64,{pictures}"></figure>')  # fmt: skip
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>massgame report: {html.escape(s["scenario"])}</title>
<meta name="generator" content="{REPORT_FORMAT}">
<style>body{{font-family:system-ui,sans-serif;max-width:60rem;margin:2rem auto;padding:0 1rem;color:#1d2330}}
table{{border-collapse:collapse;margin:0.5rem 0 1.5rem}}td,th{{border:1px solid #ccc;padding:3px 8px;font-size:13px;text-align:left}}
th{{background:#eef1f5}}.bad{{color:#b00020;font-weight:600}}img{{max-width:100%}}figure{{margin:0.5rem 0}}</style></head>
<body><h1>{html.escape(s["scenario"])}</h1>
{description_html(run, edited)}
<p>Controller: {html.escape(str(s.get("controller", "crossing")))}; {s["n_robots"]} robots in {len(run.scenario.groups)} groups;
t = 0..{s["t_end"]:g} s at Ts = {run.control_period:g} s ({s["n_steps"]} commands per robot);
integration {html.escape(s["integration"]["method"])}. {html.escape(where)}.</p>{stop}
<h2>Conditions</h2>{_table(conditions, ["condition", "worst", "where", "t (s)", "holds"])}
<h2>Figures</h2>{imgs}{story}
<h2>Flags ({len(flags)})</h2>{_table(flags, ["check", "t (s)", "robots", "detail"]) if flags else "<p>No flags.</p>"}
<h2>Robot limits</h2>{_table(limit_rows, ["limit", "value", "worst command", "robot", "t (s)", "kept"]) if limit_rows else "<p>No commands.</p>"}
<p>Saturation in the simulation: {"on" if limits.get("saturate") else "off"}.</p>
</body></html>
"""


def write_report(
    run: RunFolder, out: Path, *, edited: bool | None = None, folder: str | None = None, **_: object
) -> Path:
    atomic_write_text(out, report_html(run, edited=edited, folder=folder))
    return out


REPORT = Exporter("report", REPORT_FORMAT, ".html", write_report, "an HTML report: conditions, figures, flags, limits")
