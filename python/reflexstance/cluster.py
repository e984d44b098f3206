"""The package on Dask workers from its wheel, so that a cluster needs nothing preinstalled
but Python, pip and dask.distributed.

    from dask.distributed import Client
    from reflexstance import cluster, sweep
    client = Client("tcp://scheduler:8786")
    cluster.install_wheel(client, "target/wheels/reflexstance-0.1.0-cp310-abi3-linux_x86_64.whl")
    table = sweep.sweep(kps, kvs, scheduler=client, as_frame=True)

`install_wheel` registers a worker plugin holding the wheel's bytes: every worker, those
running now and those that join later, writes it to its local directory, installs it there
(`pip install --no-deps --target`), installs beside it any of the wheel's requirements it
does not have, and puts that directory first on its `sys.path`, so the wheel's code runs
even where another version of the package is installed. Build the wheel for the workers'
platform and Python: `pip wheel --no-deps ./python -w target/wheels` (maturin), or the
manylinux wheel for a mixed Linux cluster.
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

PACKAGE = "reflexstance"


def find_wheel(path: str | Path | None = None) -> Path | None:
    """The wheel to ship: `path`, else $REFLEXSTANCE_WHEEL, else the newest
    target/wheels/reflexstance-*.whl of the repository; None if there is none."""
    given = path or os.environ.get("REFLEXSTANCE_WHEEL")
    if given:
        wheel = Path(given)
        if not wheel.is_file() or wheel.suffix != ".whl":
            raise FileNotFoundError(f"{wheel}: not a wheel file (build one with `pip wheel --no-deps ./python -w target/wheels`)")
        return wheel
    folder = Path(__file__).resolve().parents[2] / "target" / "wheels"
    wheels = sorted(folder.glob(f"{PACKAGE}-*.whl"), key=lambda p: p.stat().st_mtime) if folder.is_dir() else []
    return wheels[-1] if wheels else None


def wheel_requirements(wheel: Path | bytes) -> list[str]:
    """The wheel's unconditional requirements (Requires-Dist without an extra marker)."""
    import io

    source = io.BytesIO(wheel) if isinstance(wheel, bytes) else wheel
    with zipfile.ZipFile(source) as z:
        name = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
        metadata = z.read(name).decode()
    requirements = []
    for line in metadata.splitlines():
        if line.startswith("Requires-Dist:"):
            requirement = line.split(":", 1)[1].strip()
            if "extra ==" not in requirement.replace("extra==", "extra =="):
                requirements.append(requirement.split(";")[0].strip())
    return requirements


def _distribution(requirement: str) -> str:
    return re.split(r"[\s<>=!~\[(]", requirement, maxsplit=1)[0]


class WheelPlugin:
    """A dask.distributed worker plugin that installs the wheel it carries (module doc)."""

    def __init__(self, wheel: str | Path):
        wheel = Path(wheel)
        self.filename = wheel.name
        self.data = wheel.read_bytes()
        self.digest = hashlib.sha256(self.data).hexdigest()[:16]
        self.name = f"{PACKAGE}-wheel-{self.digest}"

    def setup(self, worker=None):
        local = Path(getattr(worker, "local_directory", None) or os.getcwd())
        target = local / f"{PACKAGE}-wheel-{self.digest}"
        done = target / ".installed"
        if not done.is_file():
            target.mkdir(parents=True, exist_ok=True)
            wheel = target.parent / self.filename
            wheel.write_bytes(self.data)
            _pip("install", "--no-deps", "--target", str(target), str(wheel))
            missing = [r for r in wheel_requirements(self.data) if not _installed(_distribution(r))]
            if missing:
                _pip("install", "--target", str(target), *missing)
            done.write_text(self.filename)
        if str(target) not in sys.path:
            sys.path.insert(0, str(target))
        for name in [m for m in sys.modules if m == PACKAGE or m.startswith(PACKAGE + ".")]:
            del sys.modules[name]  # an older import would shadow the wheel's code
        importlib.invalidate_caches()

    def teardown(self, worker=None):
        pass


def _installed(distribution: str) -> bool:
    try:
        importlib.metadata.version(distribution)
        return True
    except importlib.metadata.PackageNotFoundError:
        return False


def _pip(*args: str) -> None:
    done = subprocess.run([sys.executable, "-m", "pip", "--disable-pip-version-check", "--quiet", *args],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"installing the {PACKAGE} wheel on a worker: pip {' '.join(args[:2])} failed "
                           f"({done.returncode}): {done.stderr.strip()[-2000:]}")


def install_wheel(client, wheel: str | Path | None = None) -> Path:
    """Installs the package's wheel (`find_wheel`) on every worker of `client`, now and on
    those that join later; returns the wheel's path. FileNotFoundError if there is none."""
    found = find_wheel(wheel)
    if found is None:
        raise FileNotFoundError("no reflexstance wheel to ship: build one with `pip wheel --no-deps ./python -w "
                                "target/wheels`, or pass wheel=PATH / set REFLEXSTANCE_WHEEL")
    import cloudpickle
    from distributed.diagnostics.plugin import WorkerPlugin

    # The workers do not have this module yet: the plugin travels by value.
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    plugin = type("ReflexStanceWheel", (WheelPlugin, WorkerPlugin), {})(found)
    client.register_plugin(plugin, name=plugin.name)
    return found


def worker_origin() -> str:
    """Where this process imports the package from (a task to check what workers run)."""
    import reflexstance

    return str(Path(reflexstance.__file__).resolve().parent)
