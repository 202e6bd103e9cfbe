"""docker-compose.yml, the Dockerfile and the README's compose section: checked statically, and run for real.

Static: the file is valid Compose (the Compose specification's JSON schema as shipped in docker-compose
1.29.2, Apache-2.0, vendored in tests/files/compose_spec.json; it declares draft 2019-09 but uses only
draft-07 keywords, so it is checked with the draft-07 validator) and every service's command is accepted
by the real CLI.

For real (marker ``docker``, ``make test-docker``): ``.ci/docker/start-dockerd`` gets a Docker engine
(host network only), ``.ci/docker/build-image`` builds the image from a Debian base made by mmdebstrap
and wheels built here (no registry, no network in the build), the test starts the embedded hub on
127.0.0.1, ``docker compose up`` runs logger, controller and emulator on it, and ``hil score`` of the
logger's log must meet the adaptive law's targets. Without Docker the test is skipped, except under
``CI=true`` or ``HIL_REQUIRE_DOCKER=1``, where it fails.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import jsonschema
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = json.loads((ROOT / "tests" / "files" / "compose_spec.json").read_text(encoding="utf-8"))
VALIDATOR = jsonschema.Draft7Validator(SCHEMA)
COMPOSE = yaml.safe_load((ROOT / "docker-compose.yml").read_text(encoding="utf-8"))
_VAR = re.compile(r"\$\{([A-Z_]+):-([^}]*)\}")


def _defaults(text: str) -> str:
    return _VAR.sub(lambda m: m.group(2), text)


def test_compose_file_validates_against_the_compose_spec_schema() -> None:
    VALIDATOR.validate(COMPOSE)


def test_a_broken_compose_file_is_rejected_by_the_schema() -> None:
    broken = {**COMPOSE, "services": {"emulator": {"network_mode": "host", "comand": ["x"]}}}
    with pytest.raises(jsonschema.ValidationError):
        VALIDATOR.validate(broken)


def test_every_service_shares_the_host_network() -> None:
    assert {name: s["network_mode"] for name, s in COMPOSE["services"].items()} == {
        "logger": "host",
        "controller": "host",
        "emulator": "host",
    }


def _argv(service: str) -> list[str]:
    return [_defaults(part) for part in COMPOSE["services"][service]["command"]]


def test_emulator_command_parses_with_the_real_cli() -> None:
    from emulator.__main__ import build_parser

    argv = _argv("emulator")
    assert argv[0] == "maxxforce-emulator"
    args = build_parser().parse_args([a.replace("/work/", str(ROOT) + "/") for a in argv[1:]])
    assert args.mode == "realtime" and getattr(args, "interface", None) is None  # the bus: the environment
    assert Path(args.scenario).is_file()


def test_every_service_takes_its_bus_from_the_environment_default_the_hub_on_loopback() -> None:
    for name, service in COMPOSE["services"].items():
        env = {key: _defaults(value) for key, value in service["environment"].items()}
        assert env["CAN_INTERFACE"] == "socketcand" and env["CAN_CHANNEL"] == "hil0", name
        assert json.loads(env["CAN_CONFIG"]) == {"host": "127.0.0.1", "port": 29536}, name


def test_no_network_of_its_own_is_created() -> None:
    assert COMPOSE["networks"] == {"default": {"name": "host", "external": True}}


def test_controller_command_parses_with_the_real_cli() -> None:
    from controller.__main__ import build_parser

    argv = _argv("controller")
    assert argv[0] == "maxxforce-controller"
    args = build_parser().parse_args(argv[1:])
    assert args.law == "adaptive"


def test_logger_command_is_accepted_by_python_can_logger() -> None:
    argv = _argv("logger")
    assert argv[:3] == ["python", "-m", "can.logger"]
    proc = subprocess.run([sys.executable, *argv[1:], "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "usage" in proc.stdout.lower()
    assert "-f" in argv and argv[argv.index("-f") + 1].endswith(".blf")


def test_console_scripts_used_by_compose_are_declared_in_pyproject() -> None:
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert 'maxxforce-emulator = "emulator.__main__:main"' in text
    assert 'maxxforce-controller = "controller.__main__:main"' in text


def test_the_build_context_holds_every_package_that_pyproject_installs() -> None:
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    packages = {p.rstrip("*") for p in project["tool"]["setuptools"]["packages"]["find"]["include"]}
    ignored = {line.strip() for line in (ROOT / ".dockerignore").read_text().splitlines()}
    assert "COPY . /src" in (ROOT / "Dockerfile").read_text(encoding="utf-8")
    assert not packages & {p.rstrip("/*") for p in ignored}


def test_the_dockerfile_defaults_to_a_python_slim_base_with_an_argument_for_another() -> None:
    dockerfile = (ROOT / "Dockerfile").read_text(encoding="utf-8")
    assert re.search(r"^ARG BASE=python:3\.\d+-slim$", dockerfile, re.M)
    assert re.search(r"^FROM \$\{BASE\}$", dockerfile, re.M)


# ------------------------------------------------------------------------------------------ for real

BUILD_IMAGE = ROOT / ".ci" / "docker" / "build-image"
README_COMMANDS = (
    ".venv/bin/can-hub",
    ".ci/docker/build-image",
    "SCENARIO=scenarios/case2.yaml docker compose up --exit-code-from emulator",
    ".venv/bin/hil score out/compose/bus.blf --scenario case2 --law adaptive",
)


def _docker_required() -> bool:
    return os.environ.get("CI") == "true" or os.environ.get("HIL_REQUIRE_DOCKER", "0") not in ("", "0")


def _no_docker(reason: str) -> None:
    if _docker_required():
        pytest.fail(f"CI=true / HIL_REQUIRE_DOCKER=1 but {reason}", pytrace=False)
    pytest.skip(reason)


def _compose() -> list[str]:
    """``docker compose`` (the plugin) where it exists, else Debian 12's ``docker-compose`` (1.29)."""
    if subprocess.run(["docker", "compose", "version"], capture_output=True).returncode == 0:
        return ["docker", "compose"]
    if shutil.which("docker-compose"):
        return ["docker-compose"]
    _no_docker("neither `docker compose` nor `docker-compose` is installed")
    raise AssertionError  # unreachable


@pytest.fixture(scope="module")
def docker_engine() -> Iterator[None]:
    """A Docker engine (.ci/docker/start-dockerd); stopped afterwards if this fixture started it."""
    proc = subprocess.run([str(ROOT / ".ci" / "docker" / "start-dockerd")], capture_output=True, text=True,
                          timeout=900)  # fmt: skip
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["start-dockerd failed"])[-1]
        _no_docker(f"no Docker engine: {last}")
    yield
    if "dockerd up (pid" in proc.stderr:
        subprocess.run([str(ROOT / ".ci" / "docker" / "stop-dockerd")], timeout=120)


def test_the_readme_compose_section_shows_the_commands_the_compose_run_runs() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("### Docker compose") :]
    section = section[: section.index("\n## ") if "\n## " in section else None]
    for command in README_COMMANDS:
        assert command in section, command


@pytest.mark.docker
def test_docker_compose_runs_the_bench_on_the_embedded_hub_and_the_logger_log_meets_the_targets(
    docker_engine: None, tmp_path: Path
) -> None:
    from bench.report import targets_met
    from transport.hub import Hub

    compose = _compose()
    env = {**os.environ, "PYTHON": sys.executable}
    build = subprocess.run([str(BUILD_IMAGE)], cwd=ROOT, env=env, capture_output=True, text=True,
                           timeout=1200)  # fmt: skip
    assert build.returncode == 0, build.stderr[-3000:]
    out = tmp_path / "compose"
    out.mkdir()
    project = ["-p", f"hilcompose{os.getpid()}"]
    with Hub(port=0) as hub:  # the embedded hub on 127.0.0.1, as `.venv/bin/can-hub` in the README
        env.update(HIL_HUB_PORT=str(hub.port), HIL_OUT=str(out), SCENARIO="scenarios/case2.yaml")
        try:
            up = subprocess.run([*compose, *project, "up", "--exit-code-from", "emulator"], cwd=ROOT, env=env,
                                capture_output=True, text=True, timeout=600)  # fmt: skip
        finally:
            subprocess.run([*compose, *project, "down"], cwd=ROOT, env=env, capture_output=True, timeout=300)
    assert up.returncode == 0, (up.stdout + up.stderr)[-3000:]
    emulator = json.loads((out / "emulator.json").read_text())
    assert emulator["sim_time_s"] == pytest.approx(20.0) and emulator["mode"] == "realtime"
    score = subprocess.run(
        [sys.executable, "-m", "bench.cli", "score", str(out / "bus.blf"), "--scenario", "case2",
         "--law", "adaptive"],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert score.returncode == 0, score.stderr[-2000:]
    metrics = json.loads((out / "bus" / "metrics.json").read_text())  # beside the log, named after it
    assert {row["cylinder"] for row in metrics["rows"]} == set(range(1, 7))
    phases = metrics["summary"]["phases"]
    assert targets_met(metrics) == {"settle": True, "ss_error": True}, (phases, emulator["commands_rejected"])
