"""Several instances of the FMU in one process (one shared library): no shared state."""
import threading

import numpy as np

H = 1e-3
PULSE = (10.0, 1.0, 1.1)
N = 3000


def alone(slave_factory, name, **params):
    s = slave_factory(name)
    s.initialize(**params)
    rows = s.run(0, N, H, pulse=PULSE)[1]
    s.free()
    return rows


def test_two_instances_side_by_side_keep_their_own_gains(slave_factory):
    a = slave_factory("a")
    b = slave_factory("b")
    a.initialize(kp=50.0, kv=10.0)
    b.initialize(kp=120.0, kv=15.0)
    rows_a, rows_b = [], []
    # Interleaved: every step of a is followed by a step of b.
    for k in range(N):
        for s, rows in ((a, rows_a), (b, rows_b)):
            s.set(M_p=PULSE[0] if 1000 <= k < 1100 else 0.0)
            s.step(k * H, H)
            rows.append(s.get("theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol",
                              "F_ta", "F_sol", "M_mus"))
    assert a.get("kp", "kv") == [50.0, 10.0] and b.get("kp", "kv") == [120.0, 15.0]
    rows_a, rows_b = np.array(rows_a), np.array(rows_b)
    assert np.max(np.abs(rows_a[:, 0] - rows_b[:, 0])) > 1e-4, "different gains, same sway?"
    # Each equals the run of a lone instance, bit for bit.
    assert rows_a.tobytes() == alone(slave_factory, "a-alone", kp=50.0, kv=10.0).tobytes()
    assert rows_b.tobytes() == alone(slave_factory, "b-alone", kp=120.0, kv=15.0).tobytes()


def test_instances_in_parallel_threads(slave_factory):
    """ctypes releases the GIL during the FMI calls, so these really run concurrently."""
    gains = [dict(kp=50.0, kv=10.0), dict(kp=80.0, kv=12.0), dict(kp=120.0, kv=15.0),
             dict(kp=50.0, kv=10.0)]
    slaves = [slave_factory(f"thread-{i}") for i in range(len(gains))]
    for s, g in zip(slaves, gains):
        s.initialize(**g)
    results, errors = [None] * len(slaves), []

    def work(i):
        try:
            results[i] = slaves[i].run(0, N, H, pulse=PULSE)[1]
        except Exception as e:  # reported below; a thread must not swallow it
            errors.append(repr(e))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(slaves))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert not errors, errors
    assert results[0].tobytes() == results[3].tobytes(), "same gains, different results"
    for i, g in enumerate(gains[:3]):
        assert results[i].tobytes() == alone(slave_factory, f"alone-{i}", **g).tobytes(), g
