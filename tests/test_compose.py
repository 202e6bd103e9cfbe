"""docker-compose.yml is valid Compose and every service's command is accepted by the real CLI.

Docker cannot run on this project's machines; the schema is the Compose specification's JSON schema
as shipped in docker-compose 1.29.2 (Apache-2.0), vendored in tests/files/compose_spec.json. It
declares draft 2019-09 but uses only draft-07 keywords, so it is checked with the draft-07 validator.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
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
    assert args.mode == "realtime" and args.interface == "socketcan" and args.channel == "vcan0"
    assert Path(args.scenario).is_file()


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


def test_dockerfile_copies_every_package_that_pyproject_installs() -> None:
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    packages = {p.rstrip("*") for p in project["tool"]["setuptools"]["packages"]["find"]["include"]}
    dockerfile = (ROOT / "Dockerfile").read_text(encoding="utf-8")
    copied = {line.split()[1] for line in dockerfile.splitlines() if line.startswith("COPY ")}
    assert packages <= copied
