"""What the commands share: exit codes, loading a scenario (exit 2 with its problems), the perturbation
options read into a ``Perturbation``, a progress bar."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from core.errors import ScenarioError
from core.files import scenario_file
from core.model.scenario import Scenario

EXIT_OK, EXIT_VIOLATION, EXIT_INVALID, EXIT_BARRIER = 0, 1, 2, 3
EXIT_INTERRUPTED = 130
"""128 + SIGINT, as a shell reports a command stopped by Ctrl-C."""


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


def load(arg: str) -> Scenario:
    """Load a scenario (a file or a preset's name) or exit 2 with the problems listed (no traceback)."""
    path = scenario_path(arg)
    try:
        return scenario_file.load_scenario(path)
    except ScenarioError as err:
        error(str(err))
    except OSError as err:
        error(f"cannot read {path}: {err.strerror or err}")
    raise SystemExit(EXIT_INVALID)


def with_duration(scenario: Scenario, duration: float | None) -> Scenario:
    """The scenario with ``--duration`` (if given), or exit 2 when it asks for more control steps than a
    scenario file may (``core.files.scenario_file.MAX_STEPS``): refused before anything runs or is written."""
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
