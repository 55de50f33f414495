"""How many threads work each kernel call of a run built for several: all, or one.

A simulation built with ``threads=C`` splits every step into ``C`` fixed chunks (its
contacts by cost, its balls and clumps by index), each with its own force buffer, so its
result depends on ``C`` only, not on how many threads execute those chunks. Whether ``C``
threads pay depends on the moment: on the peers' deposition problem, idle, two threads ran
1.0-1.45x one at 8,000 disks and 1.08-1.19x at 32,000, while two one-thread copies of the
same run side by side got 1.87x (``benchmarks/dem_lammps.py --two-cores``); beside another
busy process they ran at 0.3-0.5x of one (``benchmarks/omp_wait.py``), because a step
synchronises its threads twice and a thread whose core is taken holds its partner up.
So :class:`ThreadChooser` times the calls and runs each on all the threads or on one,
whichever it measured faster, trying the other from time to time: the chunks stay the
same, so the result is bit for bit the same whatever it chooses (a test checks this).

A run starts on all its threads where that many cores are free when it is built
(:func:`cores_free`: the runnable tasks the kernel counts right then, not the load
average, which trails by a minute and counts the run's own past), else on one, and tries
the other setting after :data:`PROBE_FIRST` timed call.
Each trial is bracketed between two calls at the current setting, so a run whose step
cost drifts (a pour filling its heap) compares like with like; a trial that confirms the
current setting by running slower doubles the interval to the next one, times how much
slower it ran (up to :data:`PROBE_MAX` calls), so a run that settles on one setting pays
for a trial about once every 64 calls; one faster but within :data:`MARGIN` is made again
as soon.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

__all__ = ["ThreadChooser", "PROBE_FIRST", "PROBE_MAX", "MARGIN",
           "MIN_STEPS", "cores_free"]

#: Calls at the current setting before the first trial of the other one ...
PROBE_FIRST = 1
#: ... and at most this many between trials once trials keep confirming it.
PROBE_MAX = 64
#: The other setting is taken when its trial ran a step at least this fraction faster
#: than the two calls around it did.
MARGIN = 0.05
#: Calls of fewer steps are run at the current setting and not timed: a block of a few
#: steps measures the call's overhead, not the threads.
MIN_STEPS = 50


def cores_free(threads: int, loadavg_text: str | None = None,
               cores: int | None = None) -> bool:
    """Whether ``threads`` cores are free for this process right now.

    Read from the 4th field of ``/proc/loadavg`` (``runnable/total``: the tasks running or
    waiting for a core at this instant, this process's calling thread among them), against
    the cores this process may use. False where that cannot be read (not Linux): the
    run then starts on one thread, the safe side beside a busy process.

    ``loadavg_text`` and ``cores`` replace what is read (for tests).
    """
    if loadavg_text is None:
        try:
            with open("/proc/loadavg") as fh:
                loadavg_text = fh.read()
        except OSError:
            return False
    try:
        runnable = int(loadavg_text.split()[3].split("/")[0])
    except (IndexError, ValueError):
        return False
    if cores is None:
        cores = (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                 else os.cpu_count() or 1)
    others = max(runnable - 1, 0)
    return cores - others >= threads


class ThreadChooser:
    """The number of threads for each kernel call of a run built for ``threads``.

    Parameters
    ----------
    threads : int
        Chunks the kernel was built with (the most threads a call can use).
    clock : callable, optional
        Seconds, for :meth:`timed` (default ``time.perf_counter``).
    start : int, optional
        The setting of the first calls: 1 (default) or ``threads``.

    Use :meth:`next` for the threads of the coming call and :meth:`record` with what it
    took, or :meth:`timed` for both.
    """

    def __init__(self, threads: int, clock: Callable[[], float] = time.perf_counter,
                 start: int = 1):
        self.threads = int(threads)
        # by default a run starts on one thread: beside a busy process a call on two costs
        # two to five on one (N 2,000-8,000 disks), idle one costs at most about 1.5 on two
        if start not in (1, self.threads):
            raise ValueError(f"start must be 1 or {self.threads}, got {start}")
        self.active = int(start)
        self.clock = clock
        self.trials = 0
        self.switches = 0
        self.steps = {}                 # threads -> steps run with them
        self._interval = PROBE_FIRST
        self._since = 0                 # timed calls at the current setting since a trial
        self._before = None             # s a step of the last timed call at the setting
        self._trial = None              # (threads, s a step) awaiting the call after it
        self._seen = set()              # settings run since the kernel was built: the
                                        # first call on each loads or compiles its kernel

    def restart(self) -> None:
        """Forget the timings (the kernel was rebuilt: other balls, another cost a step);
        the current setting stays."""
        self._since, self._before, self._trial = 0, None, None
        self._interval = PROBE_FIRST
        self._seen = set()

    def loaded(self) -> None:
        """Both settings' kernels are loaded (the caller ran each once): their first calls
        are timed like any other."""
        self._seen = {1, self.threads}

    def next(self, steps: int) -> int:
        """Threads to run a call of ``steps`` steps on."""
        if self.threads == 1 or steps < MIN_STEPS or self._trial is not None:
            return self.active
        if self._since >= self._interval and self._before is not None:
            return 1 if self.active == self.threads else self.threads
        return self.active

    def record(self, used: int, steps: int, seconds: float) -> None:
        """What a call run on ``used`` threads took: ``steps`` steps in ``seconds``."""
        self.steps[used] = self.steps.get(used, 0) + int(steps)
        if self.threads == 1 or steps < MIN_STEPS:
            return
        if used not in self._seen:
            # not timed; a trial is then simply made again on the next call
            self._seen.add(used)
            return
        per = seconds / steps
        if used != self.active:
            if self._before is None or self._trial is not None:
                return                  # not a trial of next()'s: nothing to compare with
            self.trials += 1
            self._trial = (used, per)
            return
        if self._trial is not None:
            other, t = self._trial
            self._trial = None
            ref = 0.5 * (self._before + per)
            self._since = 0
            if t < (1.0 - MARGIN) * ref:
                self.active = other
                self.switches += 1
                self._interval = PROBE_FIRST
                self._before = t
                return
            if t >= ref:
                # a trial k times slower than the setting is made 2k times less often, so
                # the trials cost about the same share of the run however bad they are
                self._interval = min(int(2 * self._interval * t / ref), PROBE_MAX)
            # a trial faster, though within the margin, is made again as soon: a run whose
            # step cost is changing (a bed filling up) may be about to make it pay
        self._since += 1
        self._before = per

    def timed(self, steps: int, call: Callable[[int], object]):
        """Run ``call(threads)`` for a call of ``steps`` steps on the chosen threads, time
        it and record it; returns what ``call`` returns."""
        used = self.next(steps)
        t0 = self.clock()
        out = call(used)
        self.record(used, steps, self.clock() - t0)
        return out

    def summary(self) -> dict:
        """Steps run on each number of threads, trials made and switches taken."""
        return {"threads": self.threads, "active": self.active,
                "steps_by_threads": dict(sorted(self.steps.items())),
                "trials": self.trials, "switches": self.switches}
