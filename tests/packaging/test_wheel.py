"""The built distribution: one import namespace, ``sparring``, with its data and web pages.

Builds the wheel as pip would, installs it into a bare folder and runs the CLI from there,
so nothing is found through the editable install's path to the repository.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    cmd = [sys.executable, "-m", "pip", "wheel", str(REPO), "--no-deps", "-q", "-w", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    (path,) = out.glob("sparring-*.whl")
    return path


@pytest.fixture(scope="module")
def installed(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    target = tmp_path_factory.mktemp("site")
    cmd = [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target)]
    subprocess.run([*cmd, str(wheel)], check=True, capture_output=True, timeout=300)
    return target


def test_every_module_is_under_the_sparring_namespace(wheel: Path) -> None:
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names}
    assert tops == {"sparring", wheel.name.split("-py")[0] + ".dist-info"}
    for pkg in ("server", "protocol", "clients", "bench"):
        assert f"sparring/{pkg}/__init__.py" in names


def test_data_and_pages_are_in_the_wheel(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for want in (
        "sparring/server/library/annotations.json",
        "sparring/server/library/clips/guard.bvh",
        "sparring/server/data/characters/kid.json",
        "sparring/protocol/README.md",
        "sparring/clients/web/index.html",
        "sparring/clients/web/src/viewer.js",
        "sparring/clients/web/node_modules/three/build/three.module.js",
        "sparring/clients/web/node_modules/three/examples/jsm/controls/OrbitControls.js",
        "sparring/clients/web/node_modules/three/examples/jsm/loaders/GLTFLoader.js",
        "sparring/clients/web/node_modules/three/examples/jsm/utils/SkeletonUtils.js",
    ):
        assert want in names, want


def _run_installed(site: Path, *code: str) -> str:
    env = {**os.environ, "PYTHONPATH": str(site)}
    cwd = site.parent  # not the repository: nothing found by accident in the working folder
    proc = subprocess.run(
        [sys.executable, *code], env=env, cwd=cwd, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_the_installed_wheel_runs_without_the_repository(installed: Path) -> None:
    where = _run_installed(installed, "-c", "import sparring.server.cli as c; print(c.__file__)")
    assert Path(where.strip()).is_relative_to(installed)
    out = _run_installed(installed, "-m", "sparring.server.cli", "characters", "--json")
    assert {c["name"] for c in json.loads(out)} >= {"kid", "giant", "master"}


def test_the_installed_server_finds_its_pages(installed: Path) -> None:
    code = "from sparring.server.output import api; print(api.WEB)"
    web = Path(_run_installed(installed, "-c", code).strip())
    assert web.is_relative_to(installed)
    assert (web / "index.html").is_file()
    assert (web / "node_modules" / "three" / "build" / "three.module.js").is_file()
