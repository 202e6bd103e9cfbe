"""Property: a mutated scenario, engine, ECU, controller or model file ends, through its node's own
command line (``--check``, no bus), in exit code 2 with exactly one line on stderr, or is valid and
then runs (both nodes in process, 0.2 s simulated) - within a time limit per file.

Hypothesis drives the mutations of :mod:`bench.fuzzfiles` (values, types, keys, nesting, aliases,
bytes, encodings) and shrinks a failing file. Derandomized: the same files on every run. The default
suite tries ``HIL_FUZZ_EXAMPLES`` (default 40) files per kind, under a minute in all on this VM; set
it higher for a longer hunt, e.g. ``HIL_FUZZ_EXAMPLES=500`` (and ``HIL_FUZZ_SHRINK=1`` to have a
failing file shrunk, which can take minutes). ``hil fuzz-files`` reports the counts.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from bench.fuzzfiles import ENDINGS, KINDS, base_document, check_file, mutate_file

EXAMPLES = int(os.environ.get("HIL_FUZZ_EXAMPLES", "40"))
#: Shrinking a failing file can take minutes (each try is a check and a run): only when asked.
PHASES = (Phase.explicit, Phase.generate) + ((Phase.shrink,) if os.environ.get("HIL_FUZZ_SHRINK") else ())
#: The longest any one file may take, check and run (the defects: 15-36 s; a file here: 0.02-2 s).
TIME_LIMIT_S = 20.0


@pytest.mark.parametrize("kind", KINDS)
def test_a_mutated_file_ends_in_one_error_line_or_a_valid_run(kind: str, tmp_path: Path) -> None:
    base = base_document(kind)
    path = tmp_path / f"{kind}.yaml"

    @settings(max_examples=EXAMPLES, derandomize=True, deadline=None, database=None, phases=PHASES,
              suppress_health_check=list(HealthCheck))  # fmt: skip
    @given(st.randoms(use_true_random=False))
    def one_file(rng) -> None:
        path.write_bytes(mutate_file(kind, base, rng))
        outcome = check_file(kind, path, tmp_path)
        assert outcome.ending in ENDINGS[:2], (outcome, path.read_bytes()[:600])
        assert outcome.seconds < TIME_LIMIT_S, (outcome, path.read_bytes()[:600])

    one_file()


def test_the_valid_file_of_each_kind_runs() -> None:
    # the mutations start from files that are valid: a refusal is the mutation's doing
    import tempfile

    import yaml

    with tempfile.TemporaryDirectory() as tmp:
        for kind in KINDS:
            path = Path(tmp) / f"{kind}.yaml"
            path.write_text(yaml.safe_dump(base_document(kind), sort_keys=False), encoding="utf-8")
            assert check_file(kind, path, Path(tmp)).ending == "valid", kind
