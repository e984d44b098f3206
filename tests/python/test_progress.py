"""Progress bars (reflexstance.progress, tqdm on stderr): shown when stderr is a terminal,
absent when it is a pipe (stdout and stderr stay clean for CSV or JSON), forced on or off by
progress=True / False; without tqdm installed, progress=None runs quietly and progress=True
says what to install.

The terminal case runs the script under a pseudo-terminal (pty), as a person's shell runs it.
"""
import fcntl
import os
import pty
import select
import struct
import subprocess
import sys
import termios
import textwrap
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
HAS_TQDM = subprocess.run([sys.executable, "-c", "import tqdm"], capture_output=True).returncode == 0

SCRIPT = textwrap.dedent("""
    import sys
    from reflexstance import progress
    flag = {"none": None, "true": True, "false": False}[sys.argv[1]]
    total = sum(x for x in progress.track(range(50), 50, flag, "work", unit="item"))
    print(total)
""")


def env():
    # The installed package where there is one (.venv-native), else the source tree.
    e = dict(os.environ)
    try:
        import reflexstance  # noqa: F401
        here = Path(reflexstance.__file__).resolve().parents[1]
    except ImportError:
        here = REPO_ROOT / "python"
    e["PYTHONPATH"] = str(here)
    return e


def piped(flag: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", SCRIPT, flag], capture_output=True, text=True, env=env(),
                          timeout=120, check=True)


def in_terminal(flag: str, size=(30, 100)) -> str:
    """stdout and stderr of the script under a pseudo-terminal of `size` (rows, columns; a
    bare pty reports 0 x 0), both going to the terminal."""
    return in_a_terminal([sys.executable, "-c", SCRIPT, flag], size)


def in_a_terminal(command, size=(30, 100)) -> str:
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", size[0], size[1], 0, 0))
    proc = subprocess.Popen(command, stdin=follower, stdout=follower, stderr=follower, env=env(), close_fds=True)
    os.close(follower)
    out = b""
    while True:
        ready, _, _ = select.select([leader], [], [], 120)
        if not ready:
            proc.kill()
            raise TimeoutError(f"no output from {command[:3]} under the pty")
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # EIO: the process ended and closed the terminal
            break
        if not chunk:
            break
        out += chunk
    os.close(leader)
    assert proc.wait(timeout=60) == 0, out
    return out.decode(errors="replace")


def test_piped_output_has_no_bar_and_stdout_is_only_the_result():
    done = piped("none")
    assert done.stdout == "1225\n"
    assert done.stderr == ""


def test_progress_false_is_quiet_even_in_a_terminal():
    text = in_terminal("false")
    assert text.strip() == "1225"


@pytest.mark.skipif(not HAS_TQDM, reason="tqdm not installed here; .venv-native has it (tests/run.sh)")
@pytest.mark.parametrize("size", [(30, 100), (0, 0)], ids=["sized", "bare-pty"])
def test_a_terminal_shows_the_bar_by_default(size):
    text = in_terminal("none", size)
    assert "work: 100%" in text and "50/50" in text and "item" in text
    assert text.rstrip().endswith("1225")


@pytest.mark.skipif(not HAS_TQDM, reason="tqdm not installed here; .venv-native has it (tests/run.sh)")
def test_progress_true_draws_on_a_pipe_too_but_only_on_stderr():
    done = piped("true")
    assert done.stdout == "1225\n"
    assert "work: 100%" in done.stderr and "50/50" in done.stderr


@pytest.mark.skipif(HAS_TQDM, reason="tqdm is installed here; .venv (the suite's) has none")
def test_without_tqdm_the_default_is_quiet_and_true_names_the_extra():
    assert piped("none").stdout == "1225\n"
    failed = subprocess.run([sys.executable, "-c", SCRIPT, "true"], capture_output=True, text=True, env=env(),
                            timeout=120)
    assert failed.returncode != 0 and "pip install 'reflexstance[progress]'" in failed.stderr


SWEEP = [sys.executable, "-m", "reflexstance.sweep", "--kp", "40,80", "--kv", "10,20", "--backend", "native"]


def _native_installed() -> bool:
    return subprocess.run([sys.executable, "-c", "import reflexstance._native"], capture_output=True,
                          env=env()).returncode == 0


@pytest.mark.skipif(not (HAS_TQDM and _native_installed()),
                    reason="needs tqdm and the native module (.venv-native, tests/run.sh)")
def test_the_sweep_command_draws_in_a_terminal_and_keeps_a_pipe_clean(tmp_path):
    piped_run = subprocess.run(SWEEP + ["--out", str(tmp_path / "piped")], capture_output=True, text=True, env=env(),
                               timeout=300, check=True)
    assert piped_run.stderr == ""
    lines = piped_run.stdout.splitlines()
    assert lines[0].split()[:3] == ["tau", "kp", "kv"] and len(lines) == 1 + 4 + 1  # header, 4 rows, "wrote ..."
    assert "%|" not in piped_run.stdout
    quiet = subprocess.run(SWEEP + ["--out", str(tmp_path / "quiet"), "--quiet", "--table",
                                    str(tmp_path / "quiet" / "t.csv")], capture_output=True, text=True, env=env(),
                           timeout=300, check=True)
    assert quiet.stdout == quiet.stderr == "" and (tmp_path / "quiet" / "t.csv").read_text().count("\n") == 5
    text = in_a_terminal(SWEEP + ["--out", str(tmp_path / "tty")])
    assert "sweep: 100%" in text and "4/4" in text and "wrote" in text


@pytest.mark.skipif(not (HAS_TQDM and _native_installed()),
                    reason="needs tqdm and the native module (.venv-native, tests/run.sh)")
def test_simulate_many_in_batches_under_a_bar_gives_the_same_results(capsys):
    import numpy as np
    import reflexstance

    starts = [{"kp": 30.0 + 7.0 * i, "kv": 12.0} for i in range(40)] + [{"kp": 1000.0}]
    kwargs = dict(stop_time=3.0, output_interval=1e-3, output=["theta", "M_mus"], threads=2)
    quiet = reflexstance.simulate_many(starts, progress=False, **kwargs)
    assert capsys.readouterr().err == ""
    shown = reflexstance.simulate_many(starts, progress=True, **kwargs)
    assert "simulate_many: 100%" in capsys.readouterr().err
    assert len(shown) == len(quiet) == 41
    for a, b in zip(quiet, shown):
        assert a.fell_at == b.fell_at
        np.testing.assert_array_equal(a.view(np.float64), b.view(np.float64))
    with pytest.raises(ValueError, match="experiment 40: "):
        reflexstance.simulate_many(starts[:40] + [{"tau": -1.0}], progress=True, **kwargs)
