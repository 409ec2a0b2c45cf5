"""The designer's test set-up (tests/app/designer/conftest.py), for the security tests of the designer."""

from __future__ import annotations

from tests.app.designer.conftest import make_designer

__all__ = ["make_designer"]
