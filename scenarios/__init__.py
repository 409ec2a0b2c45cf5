"""The preset scenarios, shipped in the wheel as ``app.scenarios`` (see pyproject.toml)."""
