"""smcgen.pipeline.executors: one executor path for run, sweep and tune; each kind gives the same results."""
import math
import sys

import numpy as np
import pytest

from smcgen.core.params import SmcgenError
from smcgen.pipeline.executors import SerialExecutor, open_executor

ITEMS = [list(np.random.default_rng(k).normal(size=50 + k)) for k in range(9)]
EXPECTED = [math.fsum(x) for x in ITEMS]


def test_serial_and_process_pool_give_the_same_sums():
    with open_executor(workers=1) as ex:
        serial = (ex.name, ex.workers, ex.map(math.fsum, ITEMS))
    with open_executor(workers=2) as ex:
        pool = (ex.name, ex.workers, ex.map(math.fsum, ITEMS))
        inner = ex.executor
    assert serial == ("serial", 1, EXPECTED)
    assert pool == ("processes", 2, EXPECTED)
    with pytest.raises(RuntimeError):  # closed on exit
        inner.submit(math.fsum, [1.0])


def test_dask_local_cluster_and_an_address_give_the_same_sums():
    distributed = pytest.importorskip("distributed", reason="dask.distributed not installed: pip install 'smcgen[dask]'")
    with open_executor(scheduler="local", dask_workers=2) as ex:
        local = (ex.name, ex.workers, ex.map(math.fsum, ITEMS))
        client = ex.executor._client
    assert local == ("dask", 2, EXPECTED)
    assert client.status == "closed"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with open_executor(scheduler=cluster.scheduler_address) as ex:
            remote = (ex.name, ex.workers, ex.map(math.fsum, ITEMS))
        assert cluster.status.name == "running"  # a cluster it did not start is left running
    assert remote == ("dask", 1, EXPECTED)


def test_missing_dask_is_one_clear_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed raises ImportError
    with pytest.raises(SmcgenError) as exc:
        with open_executor(scheduler="local", what="sweep --scheduler"):
            pass
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("sweep --scheduler 'local' needs dask.distributed")


def test_serial_executor_keeps_an_error_for_result_and_lets_an_interrupt_through():
    fut = SerialExecutor().submit(math.sqrt, -1.0)
    with pytest.raises(ValueError):
        fut.result()

    def interrupt():
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        SerialExecutor().submit(interrupt)
