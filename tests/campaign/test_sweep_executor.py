"""The calibration sweep on the shared executor: the same CSV bytes on one worker and on Dask."""

from __future__ import annotations

import pytest

from bench.calibration import sweep as S

from .conftest import need_dask

TINY = {"duration_s": 1.0, "window_s": 0.4}


def test_a_sweep_on_a_dask_local_cluster_writes_the_same_csv_as_on_one_worker(tmp_path):
    need_dask()
    one = S.run_sweep(2, tmp_path / "one", seed=0, workers=1, **TINY)
    dask = S.run_sweep(2, tmp_path / "dask", seed=0, dask="local:2", **TINY)
    assert one.read_bytes() == dask.read_bytes()


def test_a_sweep_with_a_bad_dask_option_is_a_sweep_error_before_any_point(tmp_path):
    need_dask()
    with pytest.raises(S.SweepError, match="--dask: expected local:N"):
        S.run_sweep(2, tmp_path, seed=0, dask="nowhere", **TINY)
    assert not list((tmp_path / "points").glob("*.json"))
