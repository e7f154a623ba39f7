"""Timing for the Python peers, the same rule as pbrsc's benches/support/timing.rs.

Warm up, size a sample so that it lasts at least `min_sample` seconds, then
report the median time of one call over `samples` samples.
"""

import time


def median_time(f, samples=9, min_sample=0.2):
    calls = 1
    while True:
        start = time.perf_counter()
        for _ in range(calls):
            f()
        if time.perf_counter() - start >= min_sample or calls >= 1 << 20:
            break
        calls *= 2
    times = []
    for _ in range(max(samples, 1)):
        start = time.perf_counter()
        for _ in range(calls):
            f()
        times.append((time.perf_counter() - start) / calls)
    times.sort()
    return times[len(times) // 2]
