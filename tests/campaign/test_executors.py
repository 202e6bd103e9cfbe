"""The same campaign on the local process pool and on a Dask LocalCluster: the same table."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.campaign.results import ResultStore
from bench.campaign.runner import run_campaign
from bench.executor import DaskExecutor, ExecutorError, LocalPool, make_executor

from .conftest import need_dask, without_wall_time


def _rows(out: Path) -> list[dict]:
    fmt = "parquet" if (out / "results.parquet").exists() else "csv"
    return without_wall_time(ResultStore(out, fmt).read_all())


def test_a_campaign_gives_the_same_rows_on_one_worker_and_on_a_pool_of_two(small_campaign, tmp_path):
    with LocalPool(1) as one, LocalPool(2) as two:
        run_campaign(small_campaign, tmp_path / "one", executor=one)
        run_campaign(small_campaign, tmp_path / "two", executor=two)
    assert len({row["run_id"] for row in _rows(tmp_path / "one")}) == 4
    assert _rows(tmp_path / "one") == _rows(tmp_path / "two")


def test_a_campaign_gives_the_same_rows_on_the_process_pool_and_a_dask_local_cluster(
    small_campaign, tmp_path
):
    need_dask()
    with LocalPool(2) as pool:
        run_campaign(small_campaign, tmp_path / "pool", executor=pool)
    with DaskExecutor("local:2") as dask:
        summary = run_campaign(small_campaign, tmp_path / "dask", executor=dask)
    assert summary.ran == 4 and summary.failed == 0
    assert _rows(tmp_path / "pool") == _rows(tmp_path / "dask")


def test_a_dask_local_cluster_listens_on_loopback_only():
    need_dask()
    psutil = pytest.importorskip("psutil")
    with DaskExecutor("local:1") as dask:
        info = dask._client.scheduler_info()
        addresses = [dask._client.scheduler.address, *info["workers"]]
        me = psutil.Process()
        listening = [
            c.laddr.ip
            for p in [me, *me.children(recursive=True)]
            for c in p.net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN
        ]
    assert all(a.startswith("tcp://127.0.0.1:") for a in addresses), addresses
    assert listening and set(listening) == {"127.0.0.1"}, listening


@pytest.mark.parametrize("spec", ["local", "local:0", "local:x", "udp://h:1", "tcp://host", "8786"])
def test_a_bad_dask_option_is_a_one_line_error_naming_the_allowed_forms(spec):
    need_dask()
    with pytest.raises(ExecutorError, match="^--dask") as err:
        make_executor(dask=spec)
    assert "\n" not in str(err.value)


def test_workers_and_dask_together_are_refused():
    with pytest.raises(ExecutorError, match="give one"):
        make_executor(workers=2, dask="local:2")


def test_a_job_that_raises_is_an_outcome_with_its_error_and_the_others_still_run():
    outcomes = {o.key: o for o in LocalPool(2).run(_inverse, [(k, k) for k in (0, 1, 2)])}
    assert outcomes[0].error == "ZeroDivisionError: division by zero"
    assert outcomes[1].value == 1.0 and outcomes[2].value == 0.5


def _inverse(x: int) -> float:
    return 1 / x
