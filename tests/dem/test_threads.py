"""Threads per kernel call: the same result on one thread or all, and the timing policy."""

import warnings

import numpy as np
from test_simulation import _bed, _state

from dem.threads import MIN_STEPS, PROBE_FIRST, PROBE_MAX, ThreadChooser, cores_free


def _run(sim, steps, block):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # busy-machine warning
        sim.run(steps=steps, check_every=block)


def test_the_result_does_not_depend_on_how_many_threads_run_the_chunks():
    # two chunks on two threads, on one thread throughout, and switching every call:
    # each chunk has its own buffers and the sums run in chunk order, so bit for bit equal
    a, b, c = _bed(threads=2), _bed(threads=2), _bed(threads=2)
    _run(a, 1, 1)
    _run(b, 1, 1)
    _run(c, 1, 1)
    b._chooser.next = lambda steps: 1
    turn = iter(range(10**6))
    c._chooser.next = lambda steps: 1 + next(turn) % 2
    for s in (a, b, c):
        _run(s, 3000, 100)
    assert np.array_equal(_state(a), _state(b))
    assert np.array_equal(_state(a), _state(c))
    # the first step ran on the chooser's own start (one thread, or two where the cores
    # were free at the build: dem.threads.cores_free), then 30 calls of 100
    start = 2 if cores_free(2) else 1
    first = {1: 0, 2: 0}
    first[start] = 1
    assert b.thread_use()["steps_by_threads"] == {t: n for t, n in
                                                 {1: 3000 + first[1], 2: first[2]}.items() if n}
    assert c.thread_use()["steps_by_threads"] == {1: 1500 + first[1], 2: 1500 + first[2]}
    assert _bed(threads=1).thread_use() is None


def _drive(chooser, cost, calls, steps=1000):
    """Run ``calls`` calls of ``steps`` steps through ``chooser``; ``cost(threads, k)`` is
    the seconds a step of call k takes. Returns the threads each call used."""
    used = []
    for k in range(calls):
        t = chooser.next(steps)
        used.append(t)
        chooser.record(t, steps, cost(t, k) * steps)
    return used


def test_a_run_where_one_thread_is_faster_stays_on_it_and_tries_two_rarely():
    # beside a busy process two threads ran at 0.2-0.5x of one (benchmarks/omp_wait.py)
    ch = ThreadChooser(2)
    used = _drive(ch, lambda t, k: 2.5e-6 if t == 2 else 1e-6, 40)
    # call 0 is not timed (the kernel loads), call 1 times one thread, call 2 is the first
    # on two (its kernel loads: not timed either), call 3 tries them; two threads 2.5x
    # slower: the next trial after int(2 x 1 x 2.5) = 5 calls, then int(2 x 5 x 2.5) = 25
    assert PROBE_FIRST == 1
    assert [k for k, t in enumerate(used) if t == 2] == [2, 3, 9, 35]
    assert ch.active == 1 and ch.switches == 0 and ch.trials == 3


def test_a_run_where_threads_pay_moves_to_them_and_tries_less_and_less_often():
    ch = ThreadChooser(2)
    # two threads 1.4x one, and a step costing more as the heap fills (+1 % a call)
    used = _drive(ch, lambda t, k: (1.0 if t == 2 else 1.4) * 1e-6 * 1.01**k, 400)
    # the trial of two threads (call 3, after their untimed first call) is judged against
    # the one-thread calls around it
    assert used[:6] == [1, 1, 2, 2, 1, 2] and ch.active == 2 and ch.switches == 1
    trials = [k for k, t in enumerate(used) if t == 1][3:]
    gaps = np.diff(trials)
    # each gap at least twice the last times 1.4, capped at PROBE_MAX calls and the trial
    assert np.all(gaps[1:] >= np.minimum(2 * 1.4 * gaps[:-1] - 3, PROBE_MAX + 1))
    assert gaps[-1] == PROBE_MAX + 1 == 65
    assert len(trials) + 1 == ch.trials == 11      # 4 % of the 400 calls on one thread


def test_a_trial_within_the_margin_does_not_switch_and_short_calls_are_not_timed():
    ch = ThreadChooser(2)
    _drive(ch, lambda t, k: 1e-6 if t == 2 else 0.97e-6, 30)   # 3 % is noise
    assert ch.active == 1 and ch.trials == 4 and ch.switches == 0
    short = ThreadChooser(2)
    assert set(_drive(short, lambda t, k: 1e-6, 20, steps=MIN_STEPS - 1)) == {1}
    assert short.trials == 0
    assert _drive(ThreadChooser(1), lambda t, k: 1e-6, 10) == [1] * 10


def test_a_run_starts_on_all_threads_only_where_the_cores_are_free_now():
    # /proc/loadavg's 4th field counts the tasks running or waiting this instant, the
    # reading thread among them: "1/300" on 2 cores leaves both free, "2/300" one
    assert cores_free(2, "0.50 0.40 0.30 1/300 12345", cores=2)
    assert not cores_free(2, "1.90 1.50 1.20 2/300 12345", cores=2)
    assert cores_free(1, "1.90 1.50 1.20 2/300 12345", cores=2)
    assert cores_free(4, "3.0 3.0 3.0 5/300 1", cores=8)
    assert not cores_free(2, "garbled", cores=2)
    ch = ThreadChooser(2, start=2)
    # idle: two threads 1.4x one; starting there, call 1 is timed and call 2 tries one
    # thread, so the run never spends its first calls on the slower setting
    ch.loaded()
    used = _drive(ch, lambda t, k: 1e-6 if t == 2 else 1.4e-6, 10)
    assert used[:3] == [2, 1, 2] and ch.active == 2 and ch.switches == 0
    try:
        ThreadChooser(2, start=3)
    except ValueError as exc:
        assert "start must be 1 or 2" in str(exc)
    else:
        raise AssertionError("start=3 accepted")


def test_both_kernels_load_before_the_first_timed_call():
    # the simulation runs each kernel once for no step at its first call, so the chooser
    # times the first call on either setting: the trial at the second call counts
    sim = _bed(threads=2)
    _run(sim, 200, 100)
    assert sim._chooser._seen == {1, 2}
    assert sim.thread_use()["trials"] == 1
    # nothing moved in the zero-step calls: the same state as a run that did not make them
    ref = _bed(threads=2)
    ref._loaded = True
    ref._build()
    ref._loaded = True
    _run(ref, 200, 100)
    assert np.array_equal(_state(sim), _state(ref))
