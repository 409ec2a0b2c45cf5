"""``python -m app.cli``: the ``massgame`` command."""

from __future__ import annotations

from app.cli import main

raise SystemExit(main())
