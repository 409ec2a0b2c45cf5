"""The live designer's state, for scripts and tests."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request

router = APIRouter(prefix="/api/designer", tags=["designer"])


@router.get("/state")
def designer_state(request: Request) -> dict:
    """The scenario on the designer's stage, its revision, and where the live run is."""
    session = request.app.state.session
    if session is None:
        raise HTTPException(404, detail={"error": "no designer runs in this server"})
    with session.lock:
        player = session.player
        frame = player.frame()
        return {
            "revision": session.revision,
            "scenario": session.document.doc,
            "group_ids": list(session.document.ids),  # stable ids; each person's selection is their own
            "player": {
                "status": player.status,
                "message": player.message,
                "frames": len(player.frames),
                "t": frame.t if frame else 0.0,
                "positions": frame.z.tolist() if frame is not None and len(frame.z) <= 2000 else None,
                "flags": [f.as_dict() for f in player.flags],
            },
        }
