"""What the commands share: exit codes, loading a scenario (exit 2 with its problems), the perturbation
options read into a ``Perturbation``, a progress bar."""

from __future__ import annotations

import argparse
import dataclasses
import difflib
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from core.model.scenario import Scenario

EXIT_OK, EXIT_VIOLATION, EXIT_INVALID, EXIT_BARRIER = 0, 1, 2, 3
EXIT_STRICT = 4
"""``--strict``: the run (or study) went to its end but a condition (6), (7), (8) failed or a violation was
flagged. The codes of a stop by Ctrl-C / SIGTERM (130 / 143) are ``app.stopping.Stop.exit_code``'s."""


def error(message: str) -> None:
    """One line on stderr: ``error: message``."""
    print(f"error: {message}", file=sys.stderr)


def scenario_path(arg: str) -> str:
    """A scenario argument as a file path: an existing file, else the preset of that name (``simulation1``)."""
    if Path(arg).exists():
        return arg
    from app import resources

    preset = resources.preset_path(arg)
    return str(preset) if preset is not None else arg


MAX_LISTED_FILES = 1000
"""Files of a folder looked at for a close name at most (a huge folder is not read whole for a hint)."""


def close_names(arg: str) -> list[str]:
    """The ``.json`` files beside ``arg`` and, for a bare name, the presets whose names are close to it (a
    misspelt file or preset), closest first: ``simulaton1`` -> ``["simulation1", "simulation2"]``,
    ``runs/simulaton1.json`` -> ``["runs/simulation1.json"]``."""
    from app import resources

    path = Path(arg)
    try:
        files = [f.name for _, f in zip(range(MAX_LISTED_FILES), path.parent.glob("*.json"), strict=False)]
    except OSError:  # the folder cannot be listed: no files to offer
        files = []
    beside = difflib.get_close_matches(path.name, files, n=3, cutoff=0.6)
    found = [str(path.parent / name) if str(path.parent) != "." else name for name in beside]
    if str(path.parent) == ".":  # a bare name may be a preset's; a path names a file
        stem = path.name[:-5] if path.name.endswith(".json") else path.name
        found += difflib.get_close_matches(stem, resources.preset_names(), n=3, cutoff=0.6)
    return list(dict.fromkeys(found))[:3]


def not_found(arg: str) -> str:
    """What to say of a scenario argument that is neither a file nor a preset: the close names, else the presets."""
    from app import resources

    close = close_names(arg)
    if close:
        return f"cannot read {arg}: no such file, and no preset of that name; did you mean {' or '.join(close)}?"
    presets = ", ".join(resources.preset_names())
    return f"cannot read {arg}: no such file, and no preset of that name (presets: {presets})"


def load(arg: str) -> Scenario:
    """Load a scenario (a file or a preset's name) or exit 2 with the problems listed (no traceback); a name
    that is neither is answered with the close presets and files (``did you mean simulation1?``)."""
    from core.errors import ScenarioError  # the commands' imports, where they run: see app.cli
    from core.files import scenario_file

    path = scenario_path(arg)
    try:
        return scenario_file.load_scenario(path)
    except ScenarioError as err:
        error(str(err))
    except FileNotFoundError:
        error(not_found(arg))
    except OSError as err:
        error(f"cannot read {path}: {err.strerror or err}")
    raise SystemExit(EXIT_INVALID)


def strict_failures(summary: dict) -> list[str]:
    """What ``--strict`` fails a run for (empty: nothing): the conditions (6), (7), (8) that do not hold and the
    checks that raised a violation (``core.checks.summary.summarize``'s summary; warnings do not count)."""
    c = summary["conditions"]
    failed = [label for key, label in (("mixup", "(6)"), ("min_distance", "(7)"), ("tracking", "(8)"))
              if not c[key]["holds"]]  # fmt: skip
    flagged = sorted({f["check"] for f in summary["flags"] if f["severity"] == "violation"})
    flagged_line = [f"violations flagged: {', '.join(flagged)}"] if flagged else []
    return [f"{label} violated" for label in failed] + flagged_line


def strict_exit(reasons: list[str], what: str) -> int:
    """EXIT_STRICT after one line saying why (``strict: ...``), or EXIT_OK when there is no reason."""
    if not reasons:
        return EXIT_OK
    error(f"--strict: {what}: {'; '.join(reasons)} (exit {EXIT_STRICT})")
    return EXIT_STRICT


def strict_parent(when: str = "a condition (6), (7), (8) fails or a violation is flagged") -> argparse.ArgumentParser:
    """``--strict``: a distinct non-zero exit (EXIT_STRICT) when the outcome is not clean (``when``), for scripts."""
    from app.cli.options import Parser

    p = Parser(add_help=False)
    p.add_argument("--strict", action="store_true", help=f"exit {EXIT_STRICT} when {when}")
    return p


def with_duration(scenario: Scenario, duration: float | None) -> Scenario:
    """The scenario with ``--duration`` (if given), or exit 2 when it asks for more control steps than a
    scenario file may (``core.files.scenario_file.MAX_STEPS``): refused before anything runs or is written."""
    from core.files import scenario_file  # see app.cli

    if duration is None:
        return scenario
    steps = duration / scenario.params.control_period
    if not steps <= scenario_file.MAX_STEPS:
        error(f"--duration {duration:g} s is {steps:.3g} control steps of {scenario.params.control_period:g} s, "
              f"over the limit of {scenario_file.MAX_STEPS} steps per run")  # fmt: skip
        raise SystemExit(EXIT_INVALID)
    return dataclasses.replace(scenario, duration=duration)


def perturbation(args: argparse.Namespace, scenario: Scenario):
    """The perturbation options (``options.perturbation_parent``) as a ``core.control.perception.Perturbation``,
    or None after saying on stderr what is wrong (noise on a controller it does not model)."""
    from core.control.perception import Perturbation

    try:
        found = Perturbation(
            placement=args.placement, sense_position=args.sense_pos, sense_velocity=args.sense_vel,
            actuation=args.actuation, delay=args.delay, dropout=args.dropout,
        )  # fmt: skip
    except ValueError as err:  # the types have checked each value: this is a rule between them, if any
        error(str(err))
        return None
    if found.perceives and scenario.controller != "crossing":
        error(f"sensing, actuation, delay and dropout model the crossing controller; {args.scenario} runs "
              f"{scenario.controller} (placement alone works with it)")  # fmt: skip
        return None
    return found


def progress(total: int):
    """A progress callback for the terminal (tqdm on a TTY, silent otherwise)."""
    from tqdm import tqdm

    from core.sim import stepper

    bar = tqdm(total=total, unit="step", disable=None, file=sys.stderr, dynamic_ncols=True)

    def on_step(info: stepper.StepInfo) -> None:
        if info.k > 0:
            bar.update(1)
            if info.k % 50 == 0:
                bar.set_postfix_str(f"t={info.t:.1f}s mixup={info.measurement.mixup_per_group.max():.3g}")

    return bar, on_step
