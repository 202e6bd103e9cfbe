"""Reading a YAML input file: every failure is one ``error`` line naming the file."""

from __future__ import annotations

import os
import time

import pytest

from common.yamlfile import MAX_BYTES, MAX_DEPTH, MAX_NODES, read_yaml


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
    assert str(info.value) == f"{path}: not UTF-8 text (byte 0: b'\\xff'); expected a YAML file"


def test_bad_yaml_names_the_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("a: [\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"bad\.yaml: bad YAML at line 2: "):
        read_yaml(path, "scenario file", InputError)


BILLION_LAUGHS = "\n".join(
    ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    + [f"{n}: &{n} [{', '.join([f'*{p}'] * 9)}]" for p, n in zip("abcdefgh", "bcdefghi", strict=True)]
) + "\n"


def _only_line(exc: pytest.ExceptionInfo[InputError]) -> str:
    text = str(exc.value)
    assert len(text.splitlines()) == 1 and len(text) < 300
    return text


def test_a_billion_laughs_file_fails_in_well_under_a_second_with_one_line(tmp_path):
    path = tmp_path / "laughs.yaml"
    path.write_text(BILLION_LAUGHS, encoding="utf-8")
    assert len(BILLION_LAUGHS) < 600  # 9^9 "lol" once expanded
    start = time.perf_counter()
    with pytest.raises(InputError) as info:
        read_yaml(path, "scenario file", InputError)
    assert time.perf_counter() - start < 1.0
    assert f"more than {MAX_NODES} values with the aliases expanded" in _only_line(info)


def test_aliases_within_the_limit_still_work(tmp_path):
    path = tmp_path / "anchors.yaml"
    path.write_text("base: &b {x: 1, y: [1, 2]}\nother: {<<: *b, x: 2}\n", encoding="utf-8")
    assert read_yaml(path, "scenario file", InputError) == {"base": {"x": 1, "y": [1, 2]},
                                                            "other": {"x": 2, "y": [1, 2]}}


def test_a_recursive_alias_is_refused(tmp_path):
    path = tmp_path / "loop.yaml"
    path.write_text("a: &a [1, *a]\n", encoding="utf-8")
    with pytest.raises(InputError) as info:
        read_yaml(path, "scenario file", InputError)
    assert "recursive structure" in _only_line(info)


def test_nesting_500_deep_is_a_one_line_error_not_a_recursion_error(tmp_path):
    path = tmp_path / "deep.yaml"
    path.write_text("faults: " + "[" * 500 + "]" * 500 + "\n", encoding="utf-8")
    with pytest.raises(InputError) as info:
        read_yaml(path, "scenario file", InputError)
    assert f"bad YAML at line 1: nested deeper than {MAX_DEPTH} levels" in _only_line(info)


def test_nesting_through_aliases_counts_the_expanded_depth(tmp_path):
    path = tmp_path / "deep.yaml"
    deep = "[" * 20 + "]" * 20
    path.write_text(f"a: &a {deep}\nb: {'[' * 20}*a{']' * 20}\n", encoding="utf-8")
    with pytest.raises(InputError) as info:
        read_yaml(path, "scenario file", InputError)
    assert "nested deeper than" in _only_line(info)


def test_one_latin_1_byte_names_the_file_and_its_byte_offset(tmp_path):
    path = tmp_path / "latin.yaml"
    path.write_bytes(b"name: caf\xe9\n")
    with pytest.raises(InputError) as info:
        read_yaml(path, "scenario file", InputError)
    assert _only_line(info) == f"{path}: not UTF-8 text (byte 9: b'\\xe9'); expected a YAML file"


def test_a_control_character_names_its_line_and_byte(tmp_path):
    path = tmp_path / "nul.yaml"
    path.write_text('a: 1\nb: "x\x00"\n', encoding="utf-8")
    with pytest.raises(InputError) as info:
        read_yaml(path, "scenario file", InputError)
    expected = f"{path}: bad YAML at line 2 (byte 10): character U+0000 is not allowed in YAML"
    assert _only_line(info) == expected


def test_dev_zero_is_refused_before_anything_is_read():
    start = time.perf_counter()
    with pytest.raises(InputError) as info:
        read_yaml("/dev/zero", "model file", InputError)
    assert time.perf_counter() - start < 0.5
    expected = "/dev/zero: not a regular file (a character device); expected a YAML model file"
    assert _only_line(info) == expected


def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path):
    path = tmp_path / "pipe.yaml"
    os.mkfifo(path)
    with pytest.raises(InputError) as info:
        read_yaml(path, "model file", InputError)
    assert "not a regular file (a FIFO)" in _only_line(info)


def test_a_file_over_the_size_limit_is_refused(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_text("# " + "x" * MAX_BYTES + "\na: 1\n", encoding="utf-8")
    with pytest.raises(InputError) as info:
        read_yaml(path, "scenario file", InputError)
    assert f"too large (more than {MAX_BYTES} bytes)" in _only_line(info)


@pytest.mark.parametrize("text", ["a: " + "9" * 5000, "a: 0x" + "f" * 5000, "a: 9223372036854775808"])
def test_an_integer_beyond_64_bits_is_a_one_line_error(tmp_path, text):
    path = tmp_path / "int.yaml"
    path.write_text(text + "\n", encoding="utf-8")
    with pytest.raises(InputError) as info:
        read_yaml(path, "scenario file", InputError)
    assert "bad YAML: a value cannot be read" in _only_line(info)


@pytest.mark.parametrize(
    "text", ["a: !!float xyz", "a: !!timestamp xyz", "a: !!binary 'x'", "a: !!python/tuple []"]
)
def test_a_tagged_value_that_cannot_be_built_is_a_one_line_error(tmp_path, text):
    path = tmp_path / "tag.yaml"
    path.write_text(text + "\n", encoding="utf-8")
    with pytest.raises(InputError) as info:
        read_yaml(path, "scenario file", InputError)
    assert "bad YAML" in _only_line(info)


def test_a_path_with_a_nul_character_is_a_one_line_error():
    with pytest.raises(InputError) as info:
        read_yaml("a\x00b.yaml", "model file", InputError)
    assert _only_line(info) == "a\\x00b.yaml: cannot read: the path holds a NUL character"


def test_a_long_path_keeps_its_start_and_its_file_name(tmp_path):
    path = tmp_path / ("d" * 200) / "scenario.yaml"
    with pytest.raises(InputError) as info:
        read_yaml(path, "scenario file", InputError)
    text = _only_line(info)
    assert text.startswith(str(tmp_path)[:20]) and text.endswith("dddd/scenario.yaml: no such scenario file")
