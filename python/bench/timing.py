"""The benchmarks' clock: the best of several runs."""

import time


def best(f, runs):
    """The shortest of `runs` timings of `f()`, in seconds."""
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)
