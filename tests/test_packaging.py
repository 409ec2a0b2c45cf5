"""The wheel is a working install: static/ and scenarios/ ship inside it, and the app starts from it.

The wheel is built from this checkout and installed, not editable, into a fresh virtual environment.
Only its third-party dependencies are borrowed from the project's environment (a path line in a
.pth file, so the project's editable finder is not loaded): the massgame code, pages and presets
that run are the wheel's.
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import tomllib
import urllib.request
from pathlib import Path

import pytest

from tests.app.browser import api_url, auth_headers, get_json, open_page, serving

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_folder_is_listed_in_pyproject():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for top in ("core", "app")
        for init in (ROOT / top).rglob("__init__.py")
    }
    assert found <= listed, f"packages missing from pyproject.toml: {sorted(found - listed)}"
    mapped = config["package-dir"]
    assert mapped == {"app.static": "static", "app.scenarios": "scenarios"}
    for folder in mapped.values():
        assert (ROOT / folder / "__init__.py").exists()


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """A fresh venv with the wheel installed (not editable); returns its bin folder."""
    work = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q", "-w", str(work / "dist")],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    (wheel,) = (work / "dist").glob("massgame-*.whl")
    venv = work / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    pip = venv / "bin" / "pip"
    subprocess.run([str(pip), "install", "-q", "--no-deps", str(wheel)], check=True, capture_output=True, timeout=300)
    fresh_site = subprocess.run(
        [str(venv / "bin" / "python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True, capture_output=True, text=True,
    ).stdout.strip()  # fmt: skip
    (Path(fresh_site) / "borrowed_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return venv / "bin"


def run_installed(bin_dir: Path, *args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run(
        [str(bin_dir / "massgame"), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )


def test_the_installed_code_is_the_wheels(installed, tmp_path):
    code = "import app, app.resources as r; print(app.__file__); print(r.presets_dir())"
    where = subprocess.run(
        [str(installed / "python"), "-c", code],
        cwd=tmp_path, capture_output=True, text=True, check=True,
    ).stdout.split()  # fmt: skip
    assert all(str(installed.parent) in line for line in where), where
    assert not any(str(ROOT) in line for line in where)


def test_simulate_a_preset_by_name_from_the_wheel(installed, tmp_path):
    result = run_installed(installed, "simulate", "experiment", "--duration", "1", "--out", "run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "run" / "timeline.csv").stat().st_size > 0
    assert "Experiment" in (tmp_path / "run" / "scenario.json").read_text()


def test_serve_from_the_wheel_answers_the_page_and_the_presets(installed, tmp_path):
    command = [str(installed / "massgame")]
    with serving("simulation1", data=tmp_path / "data", command=command, cwd=tmp_path) as (_, url):
        site = api_url(url).removesuffix("/api")
        landing = urllib.request.urlopen(urllib.request.Request(f"{site}/", headers=auth_headers(url)), timeout=10)
        assert b"Open the designer" in landing.read()  # static/index.html, shipped in the wheel
        assert b"<html" in open_page(url).lower()  # the designer page, through the token's cookie
        names = {p["name"] for p in get_json(api_url(url, "/presets"))}
        assert {"simulation1", "experiment", "stadium-showcase"} <= names
