"""A report a team can read before the show: one HTML page with the scenario summary, the paper's
three figures, a top view of every robot's path, the storyboard (each group's pictures, as planned
and as the robots made them), the flags and the limits check (matplotlib)."""

from __future__ import annotations

import base64
import html
import io
import textwrap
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


def picture_states(run: RunFolder) -> dict[tuple[int, int], np.ndarray]:
    """The recorded positions (N, 2) at each picture's due time t_k (the first state at or after it; t = 0
    for key 0), keyed (group index, key), in one pass over the record."""
    due = {(gi, k): (float(key.time) if k else 0.0) for gi, g in enumerate(run.scenario.groups) if len(g.keys) > 1
           for k, key in enumerate(g.keys)}  # fmt: skip
    seen: dict[tuple[int, int], np.ndarray] = {}
    for block in run.blocks():
        for t, z in zip(block.t, block.z, strict=True):
            for key, when in due.items():
                if key not in seen and t >= when - 1e-9:
                    seen[key] = np.array(z)
    return seen


def storyboard_rows(run: RunFolder, seen: dict[tuple[int, int], np.ndarray] | None = None) -> list[list[str]]:
    """One row per key of every group that has a storyboard: group, key, shape, due, morph, and how the
    picture went by ``summary.json``'s ``pictures`` (stood at, late or missed, the farthest robot from
    its place at t_k and over the hold), with the shape error (about the group's own centre, a measure
    of the shape alone) at t_k."""
    from core.checks.conditions import shape_error
    from core.checks.summary import picture_word
    from core.geometry.storyboard import composed_offsets

    verdicts = {(p["group"], p["key"]): p for p in run.summary.get("pictures", [])}
    seen = picture_states(run) if seen is None else seen
    swarm = Swarm.from_scenario(run.scenario)
    rows = []
    for gi, g in enumerate(run.scenario.groups):
        if len(g.keys) <= 1:
            continue
        members = slice(int(swarm.group_start[gi]), int(swarm.group_start[gi + 1]))
        places = composed_offsets(g)
        for k, key in enumerate(g.keys):
            row = [g.name, str(k), shape_words(key.spec, g.size), f"{key.time:g}", f"{key.morph:g}"]
            p = verdicts.get((g.name, k))
            if p is None:  # key 0, the start
                row += ["start", "", "", ""]
            else:
                far = "-" if p["worst_m"] is None else f"{p['worst_m']:.3g} / {p['worst_hold_m']:.3g}"
                stood = "-" if p["stood_at"] is None else f"{p['stood_at']:g}"
                row += [picture_word(p), stood, far, ""]
            if (gi, k) in seen:
                row[-1] = f"{shape_error(seen[gi, k][members], places[k]):.3g}"
            rows.append(row)
    return rows


STORYBOARD_HEAD = ["group", "shape", "made from", "due (s)", "morph (s)", "picture", "stood at (s)",
                   "farthest from its place at due / over the hold (m)", "shape error at due (m)"]  # fmt: skip


PICTURES_TITLE = "Storyboard: each picture when due, at its place (rings) and where the robots are (dots)"
TITLE_CHARS_PER_INCH = 13
"""About as many characters of the 8 pt suptitle fit in an inch of the figure (it is wrapped to the width)."""


def pictures_png(run: RunFolder, seen: dict[tuple[int, int], np.ndarray] | None = None) -> str | None:
    """``pictures_figure`` as a base64 PNG, None without a storyboard."""
    fig = pictures_figure(run, seen)
    if fig is None:
        return None
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def pictures_figure(run: RunFolder, seen: dict[tuple[int, int], np.ndarray] | None = None):
    """Small multiples of the storyboard: a row per group with keys, a column per key.

    Each panel shows the picture when it is due (t_k; the start for key 0) at its absolute place:
    rings where the program puts each robot, zbar^d(t_k) + P_k[j], dots where the robots are then;
    its title says how it went (on time, late by how much, missed). Rings alone when the run ended
    before. None without a storyboard.
    """
    from core.checks.summary import picture_word
    from core.geometry.storyboard import composed_offsets

    groups = [(gi, g) for gi, g in enumerate(run.scenario.groups) if len(g.keys) > 1]
    if not groups:
        return None
    swarm = Swarm.from_scenario(run.scenario)
    seen = picture_states(run) if seen is None else seen
    verdicts = {(p["group"], p["key"]): p for p in run.summary.get("pictures", [])}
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
            when = float(g.keys[k].time) if k else 0.0
            planned = np.asarray(g.path.evaluate(when)[0]).reshape(2) + places[k]
            p = verdicts.get((g.name, k))
            title = f"{g.name} {k}: due {when:g} s" + (f"\n{picture_word(p)}" if p is not None else "\nstart")
            if (gi, k) in seen:
                made = seen[gi, k][members]
                ax.scatter(made[:, 0], made[:, 1], s=6, color=g.color or "C0")
            ax.scatter(planned[:, 0], planned[:, 1], s=22, facecolors="none", edgecolors="0.55", linewidths=0.8)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_title(title, fontsize=7, color="#b00020" if p is not None and not p["holds"] else "black")
    # wrapped to the figure's width: a figure of two keys is narrower than the title's one line
    width = max(int(fig.get_figwidth() * TITLE_CHARS_PER_INCH), 20)
    fig.suptitle(textwrap.fill(PICTURES_TITLE, width), fontsize=8)
    fig.tight_layout()
    return fig


def pictures_sentence(summary: dict) -> str:
    """How many pictures stood at their places on time, and the tolerance."""
    pictures = summary.get("pictures", [])
    if not pictures:
        return ""
    held = sum(1 for p in pictures if p["holds"])
    return (f"{held} of {len(pictures)} pictures stand at their places on time and through their holds (every "
            f"robot within {pictures[0]['tolerance_m']:.3g} m of zbar^d(t) + P_k).")  # fmt: skip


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
        ["(8) tracking", f"{c['tracking']['worst_m']:.4g} m from its place over the last {s['settle_time']:g} s (tolerance {c['tracking']['tolerance_m']:.4g})", c["tracking"]["robot"] or "", f"{c['tracking']['t']:g}", "yes" if c["tracking"]["holds"] else "NO"],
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
    story = ""
    if any(len(g.keys) > 1 for g in run.scenario.groups):
        seen = picture_states(run)
        pictures = pictures_png(run, seen)
        story = (f"<h2>Storyboard</h2><p>{html.escape(pictures_sentence(s))}</p>"
                 f"{_table(storyboard_rows(run, seen), STORYBOARD_HEAD)}"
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
