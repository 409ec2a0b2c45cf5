"""The FastAPI application: REST API, static pages, and (when serving) the designer proxy."""

from __future__ import annotations

import threading

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException

from app import proxy, resources
from app.auth import PagePrefix, TokenMiddleware
from app.designer.session import Session
from app.guard import RequestGuard
from app.jobs import Jobs, RunPool
from app.parsing import ParsePool
from app.routers import designer, health, presets, scenarios, simulation
from app.runs import RunStore
from app.settings import Settings
from app.storage import ScenarioStore
from app.studies import StudyPool


def stop_work(app: FastAPI) -> None:
    """Cancel every run and the designer's studies, and kill the readers of request bodies (at a stop: before
    the server waits for its connections, so that a long request ends at once, and again at the lifespan's
    end; a second call does nothing)."""
    app.state.parse_pool.shutdown()
    app.state.run_pool.shutdown()
    if app.state.session is not None:
        app.state.session.studies.close()


def build_app(
    settings: Settings, *, session: Session | None = None, viser_port: int | None = None, viser_secret: str = ""
) -> FastAPI:
    """The FastAPI app. With a session and viser's port and secret, it also serves the designer at /designer/
    (under ``settings.prefix`` only, when there is one: ``app.auth``).

    Every request passes the RequestGuard (Host, Origin, JSON bodies), then the token when one is set, then
    the prefix.
    """
    app = FastAPI(
        title="massgame",
        version="0.1.0",
        description="Choreography of robot swarms crossing in formation (Kobayashi, Endo and Matsuno 2018).",
    )
    app.state.settings = settings
    app.state.store = ScenarioStore(settings.data_dir)
    app.state.runs = RunStore(settings.runs_kept_bytes)
    app.state.run_pool = RunPool(settings.max_concurrent_runs, settings.run_workers)
    app.state.jobs = Jobs(app.state.runs, app.state.run_pool, settings.run_time_limit)
    app.state.download_slots = threading.BoundedSemaphore(settings.max_concurrent_downloads)
    app.state.parse_pool = ParsePool(settings.parse_workers, settings.run_workers, settings.parse_time_limit)
    app.router.on_startup.extend((app.state.run_pool.warm, app.state.parse_pool.warm))
    app.router.on_shutdown.append(lambda: stop_work(app))
    app.state.session = session
    if session is not None:  # the designer's live previews get the same wall-clock bound
        for player in (session.player, session.baseline):
            player.time_limit = settings.run_time_limit
        session.studies = StudyPool.from_settings(settings)  # the same work limits and bound as REST runs
    for router in (health.router, presets.router, scenarios.router, simulation.router, designer.router):
        app.include_router(router)

    @app.exception_handler(StarletteHTTPException)  # FastAPI's HTTPException and the router's 404/405
    async def http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        detail = exc.detail if isinstance(exc.detail, dict) else {"error": str(exc.detail)}
        return JSONResponse(detail, status_code=exc.status_code, headers=exc.headers)

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        problems = [{"place": ".".join(str(p) for p in e["loc"]), "message": e["msg"]} for e in exc.errors()]
        return JSONResponse({"error": "invalid request", "problems": problems}, status_code=422)

    @app.get("/", include_in_schema=False)
    def landing() -> FileResponse:
        return FileResponse(resources.static_dir() / "index.html")

    app.mount("/static", StaticFiles(directory=resources.static_dir()), name="static")
    if session is not None and viser_port is not None:
        proxy.install(app, viser_port, viser_secret)
    app.add_middleware(PagePrefix, prefix=settings.prefix)
    if settings.token:
        app.add_middleware(TokenMiddleware, token=settings.token, prefix=settings.prefix)
    app.add_middleware(RequestGuard, allowed_hosts=(settings.host, *settings.allowed_hosts))  # outermost
    return app
