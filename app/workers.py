"""The one forkserver of the server's worker processes (runs, parses, studies) and what it preloads."""

from __future__ import annotations

import multiprocessing

PRELOAD = ["app.forkserver_signals", "app.jobs", "app.parsing", "app.studies"]
"""Modules the forkserver imports once, so that every worker it forks starts with them loaded; the first
makes every worker start with SIGINT ignored (``app.forkserver_signals``)."""


def context():
    """The forkserver context (the server has threads, so plain fork is avoided), its preload set."""
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(PRELOAD)
    return ctx
