"""A user's model on an external Dask cluster: ``dask scheduler`` and ``dask worker --nworkers 2``
started here (processes that never saw the model file), ``smcgen --model FILE tune`` and ``sweep``
with ``--scheduler`` against them give the rows of the local process pool."""
import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smcgen.cli import main

pytest.importorskip("dask.distributed", reason="dask.distributed not installed: pip install 'smcgen[dask]'")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    from dask.distributed import Client

    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    if dask is None:
        pytest.skip("the dask command is not installed (pip install 'smcgen[dask]')")
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    tmp = tmp_path_factory.mktemp("dask")
    # the workers run in another folder, with their own cache, and have no model file registered
    env = dict(os.environ, SMCGEN_CACHE=str(tmp / "worker-cache"))
    logs = [open(tmp / "scheduler.log", "w"), open(tmp / "worker.log", "w")]
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              cwd=tmp, env=env, stdout=logs[0], stderr=subprocess.STDOUT)]
    try:
        procs.append(subprocess.Popen([dask, "worker", addr, "--nworkers", "2", "--nthreads", "1", "--no-dashboard",
                                       "--local-directory", str(tmp / "work")], cwd=tmp, env=env, stdout=logs[1],
                                      stderr=subprocess.STDOUT))
        deadline = time.monotonic() + 120
        while True:
            try:
                with Client(addr, timeout=5) as c:
                    if len(c.scheduler_info()["workers"]) == 2:
                        break
            except OSError:
                pass
            if time.monotonic() > deadline or any(p.poll() is not None for p in procs):
                pytest.fail("the Dask scheduler and 2 workers did not come up: "
                            + (tmp / "scheduler.log").read_text()[-400:] + (tmp / "worker.log").read_text()[-400:])
            time.sleep(0.5)
        yield addr
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        for f in logs:
            f.close()


def _json(capsys, argv):
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 0, err
    return json.loads(out)


def test_sweep_of_a_model_file_on_an_external_cluster(cluster, repo_root, capsys):
    dc = str(repo_root / "examples" / "dc_motor.py")
    args = ["--model", dc, "sweep", "dc_motor:step", "-n", "6", "--horizon", "0.3", "--json"]
    dask = _json(capsys, args + ["--scheduler", cluster])
    pool = _json(capsys, args + ["--workers", "2"])
    assert dask["backend"] == "dask" and dask["workers"] == 2 and pool["backend"] == "processes"
    assert len(dask["rows"]) == 6
    drop = ("wall_s",)
    assert [{k: v for k, v in r.items() if k not in drop} for r in dask["rows"]] == \
           [{k: v for k, v in r.items() if k not in drop} for r in pool["rows"]]


def test_tune_of_a_model_file_on_an_external_cluster(cluster, repo_root, capsys):
    dc = str(repo_root / "examples" / "dc_motor.py")
    args = ["--model", dc, "tune", "dc_motor_smc", "--scene", "dc_motor:step", "--budget", "6", "--horizon", "0.3", "--json"]
    dask = _json(capsys, args + ["--scheduler", cluster])
    pool = _json(capsys, args + ["--workers", "2"])
    td, tp = dask["tuning"], pool["tuning"]
    assert td["backend"] == "dask" and td["workers"] == 2 and tp["backend"] == "processes"
    assert dask["parameters"] == pool["parameters"] and td["cost"] == tp["cost"]
    assert td["evaluations"] == 6 and td["history"] == tp["history"]
