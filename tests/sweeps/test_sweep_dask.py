"""`sloshval sweep --scheduler ADDRESS` on a real Dask cluster: a `dask scheduler` and two
`dask worker` processes on 127.0.0.1 (free ports, torn down by the fixture's finalizer). The map
through the cluster equals the local run bit for bit, also when a worker is killed mid-map."""

import json
import os
import signal
import textwrap
import threading
import time

import pandas as pd
import pytest

from sloshval.bench.dask_local import LocalDaskCluster
from sloshval.sweeps.core import sweep

SCENARIO = """
    name = "sweep-dask"
    [params]
    delta1 = 0.02
    delta2 = 0.02
    [excitation]
    kind = "harmonic"
    axis = "x"
    amplitude = 0.4
    omega = 1.9
    [run]
    t_end = 10.0
    dt_out = 0.1
    scipy_rtol = 1e-9
    scipy_atol = 1e-10
"""

COLUMNS = ["direction", "index", "excitation.omega", "excitation.amplitude", "x1_max", "x2_max", "x1_rms", "x2_rms",
           "impacts", "period", "diverged"]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory, request):
    """A real `dask scheduler` and two single-thread `dask worker` processes (w1, w2) on 127.0.0.1."""
    logs = tmp_path_factory.mktemp("dask")
    cl = LocalDaskCluster(workers=2, nthreads=1, logs=str(logs))
    request.addfinalizer(cl.stop)
    try:
        cl.start()
    except RuntimeError as exc:
        pytest.fail(str(exc))
    return {"address": cl.address, "scheduler": cl.scheduler, "workers": cl.workers, "logs": logs}


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "dask.toml"
    path.write_text(textwrap.dedent(SCENARIO))
    return str(path)


def _same(a, b):
    pa, pb = a.points, b.points
    assert pa[COLUMNS].equals(pb[COLUMNS])
    assert list(pa["poincare"].map(list)) == list(pb["poincare"].map(list))
    assert [c["states"] for c in a.chains] == [c["states"] for c in b.chains]


@pytest.mark.parametrize("engine", ["scipy-eq14", "mujoco-tree"])
def test_map_on_the_cluster_equals_the_local_run(cluster, scenario, tmp_path, engine):
    vary = ["excitation.omega=1.9,2.1", "excitation.amplitude=0.3,0.4"]
    kw = dict(engine=engine, settle=2, measure=2, continuation=False)
    local = sweep(scenario, vary, workers=1, **kw)
    remote = sweep(scenario, vary, scheduler=cluster["address"], out=str(tmp_path / "out"), **kw)
    assert remote.summary["meta"]["scheduler"] == cluster["address"] and remote.summary["chains"] == 4
    _same(local, remote)
    assert pd.read_parquet(tmp_path / "out" / "points.parquet")[COLUMNS].equals(local.points[COLUMNS])


def test_a_validity_map_on_the_cluster_equals_the_local_one(cluster, tmp_path):
    """The liquid's chains (each point started from the previous point's whole liquid) and the model's run on the
    cluster's workers as a sweep's do, and the map is the local map bit for bit."""
    from sloshval.validity.core import validity_map
    from tests.validity.conftest import SCENARIO as MAP

    small = tmp_path / "small.toml"
    small.write_text(open(MAP).read().replace("cells = 100", "cells = 40"))
    kw = dict(settle=2, measure=2, linear=False, nsd=False)
    local = validity_map(str(small), [0.05], [0.02], [1.5, 1.9], workers=1, **kw)
    remote = validity_map(str(small), [0.05], [0.02], [1.5, 1.9], scheduler=cluster["address"],
                          out=str(tmp_path / "map"), **kw)
    cols = ["direction", "omega", "X_liquid_m", "X_model_m", "force_liquid_N", "force_model_N", "phase_liquid",
            "phase_model", "regime"]
    assert remote.points[cols].equals(local.points[cols])


def test_a_worker_killed_mid_map_still_leaves_a_complete_identical_result(cluster, scenario, tmp_path):
    """Runs last in this module: it kills worker w2; Dask reruns its task on w1."""
    vary = ["excitation.omega=1.8,1.9,2.0,2.1", "excitation.amplitude=0.3,0.35,0.4"]
    kw = dict(engine="scipy-eq14", settle=6, measure=2, direction="up", continuation=False)
    out = tmp_path / "out"
    box = {}

    def run():
        try:
            box["result"] = sweep(scenario, vary, scheduler=cluster["address"], out=str(out), **kw)
        except BaseException as exc:  # handed to the test thread
            box["error"] = exc

    th = threading.Thread(target=run)
    th.start()
    deadline = time.monotonic() + 120
    while not (out.exists() and any(f.startswith("chain-") for f in os.listdir(out))):
        assert time.monotonic() < deadline and th.is_alive(), box.get("error", "no chain finished in 120 s")
        time.sleep(0.05)
    victim = cluster["workers"]["w2"]
    os.killpg(victim.pid, signal.SIGKILL)
    victim.wait(10)
    th.join(300)
    assert not th.is_alive(), "the map did not finish after a worker was killed"
    assert "error" not in box, box.get("error")
    remote = box["result"]
    assert remote.summary["chains"] == 3 and remote.summary["point_count"] == 12
    local = sweep(scenario, vary, workers=1, **kw)
    _same(local, remote)
    chains = [f for f in os.listdir(out) if f.startswith("chain-")]
    assert len(chains) == 3 and all(json.loads((out / f).read_text())["points"] for f in chains)
