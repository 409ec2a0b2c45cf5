"""Static checks and headless runs of a scenario sent in the body; finished runs by id."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import PlainTextResponse

from app.routers.deps import SCENARIO_BODY, RunsDep, ScenarioDep, SettingsDep
from core import checks, stepper
from core.summary import summarize

router = APIRouter(prefix="/api", tags=["simulation"])


@router.post("/check", openapi_extra=SCENARIO_BODY)
def check(scenario: ScenarioDep) -> dict:
    """The static checks (A1, A2, A4, connectivity, radii) of a scenario."""
    flags = checks.static_checks(scenario)
    return {"ok": not any(f.severity == "violation" for f in flags), "flags": [f.as_dict() for f in flags]}


def check_size(scenario, settings) -> None:
    """413 when a run is too large for one request."""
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


@router.post("/simulate", openapi_extra=SCENARIO_BODY)
async def simulate(request: Request, scenario: ScenarioDep, settings: SettingsDep, runs: RunsDep) -> dict:
    """Run a scenario headless; returns a run id and its summary (bounded in robots and steps)."""
    check_size(scenario, settings)
    slots = request.app.state.run_slots
    if not slots.acquire(blocking=False):
        raise busy(settings)
    try:
        run = await run_in_threadpool(stepper.simulate, scenario)
    except stepper.SimulationRefused as err:
        raise HTTPException(422, detail={"error": str(err), "flags": [f.as_dict() for f in err.flags]}) from None
    finally:
        slots.release()
    summary = summarize(run)
    return {"run_id": runs.add(run, summary), "summary": summary}


@router.post("/runs", status_code=202, openapi_extra=SCENARIO_BODY)
def start_run(request: Request, scenario: ScenarioDep, settings: SettingsDep) -> dict:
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
def cancel_run(request: Request, run_id: str) -> dict:
    """Cancel a background run; its thread ends at the next control step (the run so far is kept)."""
    return job_or_404(request.app.state.jobs.cancel(run_id), run_id)


@router.get("/runs/{run_id}/summary")
def run_summary(run_id: str, runs: RunsDep) -> dict:
    """The summary of a finished run."""
    summary = runs.summary(run_id)
    if summary is None:
        raise HTTPException(404, detail={"error": f"no run {run_id!r} (runs are kept in memory, newest first)"})
    return summary


@router.get("/runs/{run_id}/timeline.csv", response_class=PlainTextResponse)
def run_timeline(run_id: str, runs: RunsDep) -> PlainTextResponse:
    """The command timeline of a finished run, as CSV."""
    text = runs.timeline(run_id)
    if text is None:
        raise HTTPException(404, detail={"error": f"no run {run_id!r}"})
    return PlainTextResponse(
        text, media_type="text/csv", headers={"Content-Disposition": 'attachment; filename="timeline.csv"'}
    )
