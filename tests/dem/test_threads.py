"""Threads per kernel call: the same result on one thread or all, and the timing policy."""

import warnings

import numpy as np
from test_simulation import _bed, _state

from dem.threads import MIN_STEPS, PROBE_FIRST, PROBE_MAX, ThreadChooser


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
    # the first step ran on the chooser's own start (one thread), then 30 calls of 100
    assert b.thread_use()["steps_by_threads"] == {1: 3001}
    assert c.thread_use()["steps_by_threads"] == {1: 1501, 2: 1500}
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
