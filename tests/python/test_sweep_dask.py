"""Sweeps on Dask workers that have nothing of this package installed: the wheel travels to
them (reflexstance.cluster.install_wheel), and the rows equal those of the serial and the
threaded native sweep, bit for bit (NaN = NaN), errors included.

The workers are separate `dask worker` processes of another interpreter, the suite's .venv
(fmpy, numpy, scipy, dask; reflexstance only as the source tree, which they do not see):
$REFLEXSTANCE_WORKER_PYTHON. The wheel is $REFLEXSTANCE_WHEEL (tests/run.sh: the x86-64 one it installs in
.venv-native), else the newest in target/wheels/ built for this machine: the test checks that
its native library is the one installed here, so the workers run the code tested here.

Needs the native module and dask.distributed (tests/run.sh runs it in .venv-native).
"""
import hashlib
import os
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

try:
    import reflexstance
    from reflexstance import native  # noqa: F401  (fails where _native is not built)
    from dask.distributed import Client, LocalCluster
except ImportError as error:
    pytest.skip(f"reflexstance._native or dask.distributed not importable here ({error}); tests/run.sh runs this "
                "file in .venv-native", allow_module_level=True)

from reflexstance import cluster, frames, sweep

REPO_ROOT = Path(__file__).resolve().parents[2]
WORKER_PYTHON = Path(os.environ.get("REFLEXSTANCE_WORKER_PYTHON", REPO_ROOT / ".venv" / "bin" / "python"))
KPS, KVS, TAUS = (30.0, 80.0, 160.0, 1000.0), (5.0, 15.0, 25.0), (0.05, -0.05)


def same_rows(a, b) -> bool:
    return len(a) == len(b) and all(x.keys() == y.keys() and all(frames.same_value(x[k], y[k]) for k in x)
                                    for x, y in zip(a, b))


@pytest.fixture(scope="module")
def wheel() -> Path:
    found = cluster.find_wheel(os.environ.get("REFLEXSTANCE_WHEEL") or _newest_wheel())
    assert found is not None, "no wheel in target/wheels: `pip install ./python` (tests/run.sh) leaves one there"
    installed = Path(reflexstance.__file__).parent
    library = next(installed.glob("_native*.so"))
    with zipfile.ZipFile(found) as z:
        shipped = z.read(f"reflexstance/{library.name}")
    assert hashlib.sha256(shipped).digest() == hashlib.sha256(library.read_bytes()).digest(), \
        f"{found} is not the build installed here ({library})"
    return found


def _newest_wheel():
    # target/wheels/ may hold other platforms' wheels too (tools/build_wheels.sh): this machine's only.
    import platform
    wheels = sorted((REPO_ROOT / "target" / "wheels").glob(f"reflexstance-*linux*_{platform.machine()}.whl"),
                    key=lambda p: p.stat().st_mtime)
    return wheels[-1] if wheels else None


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    assert WORKER_PYTHON.is_file(), f"{WORKER_PYTHON}: the workers' interpreter (tests/run.sh makes .venv)"
    work = tmp_path_factory.mktemp("workers")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    with LocalCluster(n_workers=0, dashboard_address=":0", scheduler_port=0) as scheduler, Client(scheduler) as c:
        workers = [subprocess.Popen([str(WORKER_PYTHON), "-m", "distributed.cli.dask_worker", scheduler.scheduler_address,
                                     "--nthreads", "1", "--no-dashboard", "--local-directory", str(work / f"w{i}")],
                                    env=env, cwd=work, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                   for i in range(2)]
        try:
            c.wait_for_workers(2, timeout=120)
            yield c
        finally:
            for w in workers:
                w.terminate()
            for w in workers:
                w.wait(timeout=60)


def test_the_workers_get_the_package_from_the_wheel_and_give_the_same_rows(client, wheel):
    def where_is_the_package():  # defined here: sent by value (the workers cannot import this file)
        try:
            import reflexstance as r
            return str(Path(r.__file__).parent)
        except ImportError as e:
            return f"not importable: {e}"

    before = client.run(where_is_the_package)
    assert all(v.startswith("not importable") for v in before.values()), before
    t0 = time.perf_counter()
    on_dask = sweep.sweep(KPS, KVS, TAUS, scheduler=client, wheel=wheel, backend="native", progress=False)
    print(f"Dask sweep of {len(on_dask)} experiments on 2 fresh workers, wheel installed: {time.perf_counter() - t0:.1f} s")
    after = client.run(cluster.worker_origin)
    assert all("reflexstance-wheel-" in v for v in after.values()), after
    serial = sweep.sweep(KPS, KVS, TAUS, n_workers=1, backend="native", progress=False)
    threaded = sweep.sweep(KPS, KVS, TAUS, n_workers=2, backend="native", progress=False)
    assert same_rows(serial, threaded)
    assert same_rows(serial, on_dask)
    statuses = [r["status"] for r in serial]
    assert {"settled", "clonus", "fell"} <= set(statuses)
    assert sum(s.startswith("error") for s in statuses) == len(KPS) * len(KVS)  # tau < 0 refused, one row each
    assert all("tau" in s for s in statuses if s.startswith("error"))


def test_a_dask_sweep_as_a_frame_with_its_progress_on_stderr(client, wheel, capsys):
    table = sweep.sweep(KPS[:2], KVS, (0.05,), scheduler=client, wheel=wheel, backend="native", as_frame=True,
                        progress=True)
    captured = capsys.readouterr()
    assert captured.out == "" and "100%" in captured.err and f"{len(table)}/{len(table)}" in captured.err
    assert list(table.columns) == list(sweep.COLUMNS) and table.attrs["units"]["kv"] == "s/m"
    rows = sweep.sweep(KPS[:2], KVS, (0.05,), n_workers=1, backend="native")
    assert same_rows(table.to_dict("records"), rows)
