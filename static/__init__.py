"""The web assets, shipped in the wheel as ``app.static`` (see pyproject.toml)."""
