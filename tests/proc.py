"""Processes read from /proc (Linux): a process's tree, which of them are still there, their CPU time."""

from __future__ import annotations

import os

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def _stat(pid: int) -> list[str] | None:
    """The fields of /proc/PID/stat after the command's name (field 3, the state, first); None if gone."""
    try:
        text = open(f"/proc/{pid}/stat").read()
    except OSError:
        return None
    return text[text.rindex(")") + 2 :].split()


def descendants(root: int) -> dict[int, int]:
    """Every process below ``root`` now: pid -> its start time (clock ticks since boot), which tells a
    process from a later one given the same pid."""
    parents: dict[int, tuple[int, int]] = {}
    for name in os.listdir("/proc"):
        if name.isdigit() and (fields := _stat(int(name))) is not None:
            parents[int(name)] = (int(fields[1]), int(fields[19]))
    found: dict[int, int] = {}
    todo = [root]
    while todo:
        here = todo.pop()
        for pid, (ppid, start) in parents.items():
            if ppid == here and pid not in found:
                found[pid] = start
                todo.append(pid)
    return found


def still_there(processes: dict[int, int]) -> dict[int, str]:
    """Of ``processes`` (pid -> start time, from ``descendants``), those still running (zombies are not):
    pid -> command line."""
    left = {}
    for pid, start in processes.items():
        fields = _stat(pid)
        if fields is not None and int(fields[19]) == start and fields[0] != "Z":
            try:
                left[pid] = open(f"/proc/{pid}/cmdline").read().replace("\0", " ")[:160]
            except OSError:
                continue
    return left


def cpu_seconds(pids) -> dict[int, float]:
    """CPU time (user + system) of each process still there, s."""
    out = {}
    for pid in pids:
        fields = _stat(pid)
        if fields is not None:
            out[pid] = (int(fields[11]) + int(fields[12])) / CLOCK_TICKS
    return out
