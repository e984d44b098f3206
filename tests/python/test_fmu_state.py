"""FMU state: get/set rollback, serialization into a second instance and into another
process. "Bit-identical" is meant literally: the continued outputs compare equal as bytes.

The snapshot is taken at t = 3 s, in the middle of the oscillation after a push, so the
delay history (tau = 50 ms back) and the solver state matter for the continuation.
"""
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmu_helpers import OUTPUTS

H = 1e-3
PULSE = (10.0, 1.0, 1.1)
K_SNAPSHOT = 3000  # t = 3 s
K_END = 4000


def prepared(slave_factory, name="a", kp=80.0):
    s = slave_factory(name)
    s.initialize(kp=kp)
    s.run(0, K_SNAPSHOT, H, pulse=PULSE)
    return s


def continuation(slave):
    return slave.run(K_SNAPSHOT, K_END, H, pulse=PULSE)[1]


def identical(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def test_get_set_rollback_continues_bit_identically(slave_factory):
    s = prepared(slave_factory)
    state = s.fmu.getFMUstate()
    first = continuation(s)
    assert np.max(np.abs(first[:, 0])) > 1e-5, "still moving at the snapshot"
    s.fmu.setFMUstate(state)
    second = continuation(s)
    assert identical(first, second)
    # and a second rollback to the same state, after running elsewhere
    s.run(K_END, K_END + 500, H)
    s.fmu.setFMUstate(state)
    assert identical(first, continuation(s))
    s.fmu.freeFMUstate(state)


def test_state_includes_the_inputs(slave_factory):
    """Snapshot in the middle of the push with M_p = 10 set; after the rollback, steps
    without calling setReal must see M_p = 10 again, not whatever was set last."""
    s = slave_factory("inputs")
    s.initialize()
    s.run(0, 1050, H, pulse=PULSE)  # M_p = 10 from t = 1.0
    assert s.get("M_p") == [10.0]
    state = s.fmu.getFMUstate()
    _, with_push = s.run(1050, 1100, H)  # M_p stays 10
    s.set(M_p=-30.0)
    s.run(1100, 1200, H)
    s.fmu.setFMUstate(state)
    assert s.get("M_p") == [10.0]
    _, again = s.run(1050, 1100, H)
    assert identical(with_push, again)
    s.fmu.freeFMUstate(state)


def test_serialized_state_continues_bit_identically_in_a_second_instance(slave_factory):
    a = prepared(slave_factory, "a", kp=80.0)
    state = a.fmu.getFMUstate()
    blob = a.fmu.serializeFMUstate(state)
    a.fmu.freeFMUstate(state)
    assert isinstance(blob, bytes) and len(blob) > 0
    first = continuation(a)

    b = slave_factory("b")
    b.initialize()  # default kp = 50: the state must bring kp = 80 with it
    restored = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(restored)
    b.fmu.freeFMUstate(restored)
    assert b.get("kp") == [80.0]
    assert identical(first, continuation(b))


def test_serialization_is_deterministic_and_pointer_free(slave_factory, model_description,
                                                         unzip_dir, tmp_path):
    """The same run serialized in this process and in a fresh Python process gives the
    same bytes (no addresses inside), and a state serialized here continues bit-identically
    there."""
    a = prepared(slave_factory, "a", kp=80.0)
    state = a.fmu.getFMUstate()
    blob = a.fmu.serializeFMUstate(state)
    assert a.fmu.serializeFMUstate(state) == blob, "serializing twice gives other bytes"
    a.fmu.freeFMUstate(state)
    first = continuation(a)

    blob_file = tmp_path / "state.bin"
    blob_file.write_bytes(blob)
    script = tmp_path / "restore.py"
    script.write_text(textwrap.dedent(f"""
        import sys
        import numpy as np
        sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})
        from fmpy import read_model_description
        from fmu_helpers import Slave
        md = read_model_description({str(unzip_dir)!r})
        H, PULSE = {H!r}, {PULSE!r}
        # 1. the same run from scratch (same instance name): the serialized state must
        #    have the same bytes
        s = Slave(md, {str(unzip_dir)!r}, "a")
        s.initialize(kp=80.0)
        s.run(0, {K_SNAPSHOT}, H, pulse=PULSE)
        st = s.fmu.getFMUstate()
        open({str(tmp_path / 'state_other.bin')!r}, "wb").write(s.fmu.serializeFMUstate(st))
        s.fmu.freeFMUstate(st)
        s.free()
        # 2. continue from the state serialized by the parent process
        r = Slave(md, {str(unzip_dir)!r}, "restored")
        r.initialize()
        st = r.fmu.deSerializeFMUstate(open({str(blob_file)!r}, "rb").read())
        r.fmu.setFMUstate(st)
        r.fmu.freeFMUstate(st)
        _, rows = r.run({K_SNAPSHOT}, {K_END}, H, pulse=PULSE)
        np.save({str(tmp_path / 'rows.npy')!r}, rows)
        r.free()
    """))
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "state_other.bin").read_bytes() == blob
    assert identical(first, np.load(tmp_path / "rows.npy"))


@pytest.mark.parametrize("mangle", ["truncated", "header-only", "garbage", "one-byte-short"])
def test_bad_serialized_state_is_refused_and_the_instance_survives(slave_factory, mangle):
    a = prepared(slave_factory, "a", kp=80.0)
    state = a.fmu.getFMUstate()
    blob = a.fmu.serializeFMUstate(state)
    a.fmu.freeFMUstate(state)
    first = continuation(a)

    bad = {
        "truncated": blob[: len(blob) // 2],
        "header-only": blob[:8],
        "garbage": bytes((i * 37 + 11) % 256 for i in range(len(blob))),  # a foreign state
        "one-byte-short": blob[:-1],
    }[mangle]
    b = prepared(slave_factory, "b", kp=80.0)
    n = len(b.messages)
    with pytest.raises(FMICallException):
        st = b.fmu.deSerializeFMUstate(bad)
        b.fmu.setFMUstate(st)
    assert b.errors_after(n), "no error message logged"
    assert identical(first, continuation(b)), "the refused state corrupted the instance"
