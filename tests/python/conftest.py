"""Fixtures of the Python module's tests: what CTest passes in (tests/CMakeLists.txt, python.module)."""
import json
import os
import pathlib
import subprocess

import pytest


def _env(name):
    value = os.environ.get(name)
    if not value:
        pytest.fail(f"{name} is not set: run these tests through ctest (python.module)")
    return pathlib.Path(value)


@pytest.fixture(scope="session")
def cli():
    return _env("KEYPOSE_CLI")


@pytest.fixture(scope="session")
def model():
    return _env("KEYPOSE_TEST_MODEL")


@pytest.fixture(scope="session")
def sample():
    return _env("KEYPOSE_SAMPLE")


@pytest.fixture(scope="session")
def frame(sample):
    return sample / "bottle_0" / "texture_5_pose_0"


@pytest.fixture(scope="session")
def densefusion_work():
    """cli.densefusion's folder: a corpus with registered depth and a 4-step DenseFusion model."""
    return _env("KEYPOSE_DENSEFUSION_WORK")


@pytest.fixture(scope="session")
def cad():
    return _env("KEYPOSE_CAD")


@pytest.fixture(scope="session")
def build_dir():
    return _env("KEYPOSE_BUILD")


@pytest.fixture(scope="session")
def source_dir():
    return pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def run_cli(cli):
    """Runs the tool; returns its stdout, failing the test with its stderr on a non-zero exit."""

    def run(*args):
        r = subprocess.run([str(cli), *map(str, args)], capture_output=True, text=True)
        assert r.returncode == 0, f"keypose {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}"
        return r.stdout

    return run


@pytest.fixture(scope="session")
def cli_json(run_cli, tmp_path_factory):
    """The tool's --out JSON of a command."""

    def run(*args):
        out = tmp_path_factory.mktemp("cli") / "out.json"
        run_cli(*args, "--out", out)
        return json.loads(out.read_text())

    return run
