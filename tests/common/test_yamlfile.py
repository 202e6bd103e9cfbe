"""Reading a YAML input file: every failure is one ``error`` line naming the file."""

from __future__ import annotations

import pytest

from common.yamlfile import read_yaml


class InputError(Exception):
    """Stands in for a loader's own error type."""


def test_a_mapping_is_returned(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text("a: 1\n", encoding="utf-8")
    assert read_yaml(path, "scenario file", InputError) == {"a": 1}


def test_a_missing_file_is_named(tmp_path):
    path = tmp_path / "missing.yaml"
    with pytest.raises(InputError, match=r"^.*missing\.yaml: no such scenario file$"):
        read_yaml(path, "scenario file", InputError)


def test_a_directory_cannot_be_read(tmp_path):
    with pytest.raises(InputError, match=r": cannot read: Is a directory$"):
        read_yaml(tmp_path, "scenario file", InputError)


def test_a_binary_file_is_an_input_error_not_a_traceback(tmp_path):
    path = tmp_path / "bus.blf"
    path.write_bytes(b"\xff\xfe\x00LOGG")
    with pytest.raises(InputError) as info:
        read_yaml(path, "scenario file", InputError)
    assert str(info.value) == f"{path}: not UTF-8 text (byte 0); expected a YAML file"


def test_bad_yaml_names_the_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("a: [\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"bad\.yaml: bad YAML at line 2: "):
        read_yaml(path, "scenario file", InputError)
