"""Static checks and headless runs of a scenario sent in the body; finished runs by id."""

from __future__ import annotations

import asyncio
import threading
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse

from app import jobs
from app.routers.deps import SCENARIO_BODY, CheckedDep, RunsDep, ScenarioDep, SettingsDep
from core.files import run_writer
from core.studies import work

router = APIRouter(prefix="/api", tags=["simulation"])


@router.post("/check", openapi_extra=SCENARIO_BODY)
def check(checked: CheckedDep) -> dict:
    """The static checks (A1, A2, A4, connectivity, stiffness, radii) of a scenario."""
    return checked


def check_size(scenario, settings) -> None:
    """413 when a run is too large for one request: robots, steps, robot-steps, or its work."""
    n = sum(g.size for g in scenario.groups)
    k = scenario.n_steps
    if n > settings.api_max_robots or k > settings.api_max_steps or n * k > settings.api_max_robot_steps:
        raise HTTPException(
            413,
            detail={
                "error": f"too large for one request: {n} robots x {k} steps; the limits are {settings.api_max_robots} "
                f"robots, {settings.api_max_steps} steps and {settings.api_max_robot_steps} robot-steps "
                "(use the command line for larger runs)"
            },
        )
    refusal = work.check_run(scenario, settings.work_limits)
    if refusal is not None:
        raise HTTPException(413, detail=refusal.as_dict())


def busy(settings) -> HTTPException:
    """429 when every run slot is taken."""
    return HTTPException(
        429,
        detail={"error": f"busy: {settings.max_concurrent_runs} runs in progress; retry in a moment"},
        headers={"Retry-After": "1"},
    )


def job_or_404(job, run_id: str) -> dict:
    if job is None:
        raise HTTPException(404, detail={"error": f"no background run {run_id!r}"})
    return job.as_dict()


POLL = 0.1  # s between looks at a synchronous run's client


def slot_free(request: Request, settings: SettingsDep) -> None:
    """429 at once, before the body is read and parsed, when every run slot is busy."""
    pool: jobs.RunPool = request.app.state.run_pool
    if pool.busy >= pool.size:
        raise busy(settings)


SlotFree = Annotated[None, Depends(slot_free)]


@router.post("/simulate", openapi_extra=SCENARIO_BODY)
async def simulate(
    request: Request, _free: SlotFree, scenario: ScenarioDep, settings: SettingsDep, runs: RunsDep
) -> dict:
    """Run a scenario headless; returns a run id and its summary (bounded in robots, steps, work and
    wall-clock time; cancelled when the client disconnects)."""
    check_size(scenario, settings)
    pool: jobs.RunPool = request.app.state.run_pool
    slot = pool.acquire()
    if slot is None:
        raise busy(settings)
    work = pool.submit(slot, scenario, settings.run_time_limit)
    future = asyncio.wrap_future(work)
    try:
        while not future.done():
            await asyncio.wait({future}, timeout=POLL)
            if not future.done() and await request.is_disconnected():
                pool.cancel(slot, work)  # the worker ends at its next step; the slot is freed then
                future.add_done_callback(lambda f: f.exception())  # nobody reads it
                return {"error": "the client disconnected; the run was cancelled"}
    except asyncio.CancelledError:
        pool.cancel(slot, work)
        raise
    try:
        outcome: jobs.Outcome = future.result()
    except Exception as err:  # a worker that died (killed, out of memory) or a bug: a JSON 500
        raise HTTPException(500, detail={"error": f"the run failed: {type(err).__name__}: {err}"}) from None
    if outcome.refused is not None:
        raise HTTPException(422, detail={"error": outcome.refused, "flags": outcome.flags})
    run, summary = outcome.run, outcome.summary
    run_id = runs.add(run, summary)
    answer = {"run_id": run_id, "summary": summary}
    if run_id is None:
        answer["message"] = runs.too_large(run)
    elif run.stop is not None and run.stop.reason == "time-limit":
        answer["message"] = run.stop.message
    return answer


@router.post("/runs", status_code=202, openapi_extra=SCENARIO_BODY)
def start_run(request: Request, _free: SlotFree, scenario: ScenarioDep, settings: SettingsDep) -> dict:
    """Start a run in the background; poll GET /api/runs/{id}, cancel with DELETE /api/runs/{id}."""
    check_size(scenario, settings)
    job = request.app.state.jobs.start(scenario)
    if job is None:
        raise busy(settings)
    return job.as_dict()


@router.get("/runs/{run_id}")
def run_status(request: Request, run_id: str) -> dict:
    """Where a background run is: running, finished, stopped, cancelled or refused, and its step."""
    return job_or_404(request.app.state.jobs.get(run_id), run_id)


@router.delete("/runs/{run_id}")
async def cancel_run(request: Request, run_id: str) -> dict:
    """Cancel a background run: it ends at the next control step (the run so far is kept). Waits up to
    10 s for that end without holding the server."""
    job = request.app.state.jobs.cancel(run_id)
    if job is not None and job.future is not None and not job.future.done():
        await asyncio.wait({asyncio.wrap_future(job.future)}, timeout=10.0)
    return job_or_404(job, run_id)


@router.get("/runs/{run_id}/summary")
def run_summary(run_id: str, runs: RunsDep) -> dict:
    """The summary of a finished run."""
    summary = runs.summary(run_id)
    if summary is None:
        raise HTTPException(404, detail={"error": f"no run {run_id!r} (runs are kept in memory, newest first)"})
    return summary


def _download(request: Request, run_id: str, runs, settings, kind: str) -> StreamingResponse:
    run = runs.get(run_id)
    if run is None:
        raise HTTPException(404, detail={"error": f"no run {run_id!r}"})
    downloads: threading.BoundedSemaphore = request.app.state.download_slots
    if not downloads.acquire(blocking=False):
        raise HTTPException(
            429,
            detail={"error": f"busy: {settings.max_concurrent_downloads} downloads in progress; retry in a moment"},
            headers={"Retry-After": "1"},
        )
    if kind == "csv":
        return Download(run_writer.iter_timeline_csv(run), downloads, filename="timeline.csv")
    return Download(
        run_writer.iter_timeline_parquet(run),
        downloads,
        filename="timeline.parquet",
        media_type="application/vnd.apache.parquet",
    )


@router.get("/runs/{run_id}/timeline.csv", response_class=StreamingResponse)
def run_timeline(request: Request, run_id: str, runs: RunsDep, settings: SettingsDep) -> StreamingResponse:
    """The command timeline of a finished run, as CSV, streamed from its record in pieces (at most
    ``max_concurrent_downloads`` built at once; more are answered 429)."""
    return _download(request, run_id, runs, settings, "csv")


@router.get("/runs/{run_id}/timeline.parquet", response_class=StreamingResponse)
def run_timeline_parquet(request: Request, run_id: str, runs: RunsDep, settings: SettingsDep) -> StreamingResponse:
    """The command timeline of a finished run, as one Parquet file (a row group per block of its
    record), streamed block by block; the same columns as timeline.csv, the same float64s."""
    return _download(request, run_id, runs, settings, "parquet")


class Download(StreamingResponse):
    """A file streamed from a generator of text or bytes chunks (each built off the event loop); its
    download slot is freed when the response ends, however it ends (done, client gone, error)."""

    def __init__(
        self, chunks, slot: threading.BoundedSemaphore, *, filename: str, media_type: str = "text/csv; charset=utf-8"
    ) -> None:
        super().__init__(
            encoded(chunks),
            media_type=media_type,
            headers={"Content-Disposition": f'attachment; filename="{filename}"'},
        )
        self._slot = slot
        self._released = False

    def release(self) -> None:
        if not self._released:
            self._released = True
            self._slot.release()

    async def __call__(self, scope, receive, send) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            self.release()


async def encoded(chunks):
    while (chunk := await run_in_threadpool(next, chunks, None)) is not None:
        yield chunk.encode() if isinstance(chunk, str) else chunk
