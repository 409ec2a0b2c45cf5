"""Loading: a file read within its limits (a regular file, at most MAX_FILE_BYTES), decoded, counted,
validated and converted, every problem reported with its place in the file."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

import numpy as np
import pydantic

from core.errors import Problem, ScenarioError
from core.files.scenario_file.collector import collector_paused
from core.files.scenario_file.convert import to_scenario
from core.files.scenario_file.limits import MAX_FILE_BYTES, cost_problems
from core.files.scenario_file.problems import jump_problems, problems_from, semantic_problems, storyboard_problems
from core.files.scenario_file.resolve import resolve_shapes
from core.files.scenario_file.schema import FORMAT, FORMAT_2, FORMATS, ScenarioModel, ScenarioModel2, points_array
from core.model.scenario import Scenario


def parse_scenario(text: str | bytes, source: str | None = None) -> Scenario:
    """Parse and validate a scenario from JSON text.

    Args:
        text: the file's content.
        source: a name for messages (a path or an upload name).

    Raises:
        ScenarioError: with every problem and its place.
    """
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError(
            [Problem("", f"file is {len(text)} bytes, over the limit of {MAX_FILE_BYTES} bytes")], source
        )
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as e:
            raise ScenarioError([Problem("", f"not UTF-8 text (byte {e.start})")], source) from None
    with collector_paused():
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise ScenarioError(
                [Problem(f"line {e.lineno}, column {e.colno}", f"malformed JSON: {e.msg}")], source
            ) from None
        except RecursionError:
            raise ScenarioError([Problem("", "malformed JSON: nested too deeply")], source) from None
        except ValueError as e:  # an integer of more than sys.get_int_max_str_digits() digits
            raise ScenarioError([Problem("", f"malformed JSON: {e}")], source) from None
        return scenario_from_data(data, source)


def scenario_from_data(data: Any, source: str | None = None) -> Scenario:
    """Validate a decoded JSON document and convert it to a Scenario."""
    if not isinstance(data, dict):
        raise ScenarioError([Problem("", "expected a JSON object at the top level")], source)
    if data.get("format") not in (None, *FORMATS):
        raise ScenarioError(
            [Problem("format", f"unsupported format {data.get('format')!r}; expected {FORMAT!r} or {FORMAT_2!r}")],
            source,
        )
    problems = cost_problems(data)
    if problems:
        raise ScenarioError(problems, source)
    version2 = data.get("format") == FORMAT_2
    try:
        model = (ScenarioModel2 if version2 else ScenarioModel).model_validate(data)
    except pydantic.ValidationError as err:
        raise ScenarioError(problems_from(err), source) from None
    shapes: list[list[np.ndarray]] | None = None
    if version2:
        shapes, problems = resolve_shapes(model)
        if problems:
            raise ScenarioError(problems, source)
    formations = [s[0] for s in shapes] if shapes is not None else [points_array(g.formation) for g in model.groups]
    problems, edges = semantic_problems(model, formations)
    if problems:
        raise ScenarioError(problems, source)
    if shapes is None:
        return to_scenario(model, edges)
    problems = storyboard_problems(model, shapes)
    if problems:
        raise ScenarioError(problems, source)
    scenario = to_scenario(model, edges, shapes=shapes)
    problems = jump_problems(scenario)  # the assignment runs here (and is kept for the run)
    if problems:
        raise ScenarioError(problems, source)
    return scenario


_NOT_REGULAR = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _not_regular(mode: int) -> Problem | None:
    if stat.S_ISREG(mode):
        return None
    kind = next((name for test, name in _NOT_REGULAR if test(mode)), "not a file")
    return Problem("", f"not a regular file but {kind}: a scenario is read from a regular file")


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Load a scenario file. Raises ScenarioError (with places) or OSError (missing, unreadable).

    Only a regular file is read (``/dev/zero`` never ends, a FIFO blocks until a writer comes, a
    directory has no text), and at most MAX_FILE_BYTES + 1 bytes of it, whatever its size says.
    """
    path = Path(path)
    problem = _not_regular(path.stat().st_mode)  # stat first: opening a FIFO blocks
    if problem is not None:
        raise ScenarioError([problem], str(path))
    # Non-blocking, so that a FIFO swapped in after the stat cannot block; checked again on the fd.
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    with os.fdopen(fd, "rb") as f:
        info = os.fstat(f.fileno())
        problem = _not_regular(info.st_mode)
        if problem is None and info.st_size > MAX_FILE_BYTES:
            problem = Problem("", f"file is {info.st_size} bytes, over the limit of {MAX_FILE_BYTES} bytes")
        if problem is not None:
            raise ScenarioError([problem], str(path))
        text = f.read(MAX_FILE_BYTES + 1)
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError([Problem("", f"file is over the limit of {MAX_FILE_BYTES} bytes")], str(path))
    return parse_scenario(text, str(path))
