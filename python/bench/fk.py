"""Per-pose time of `Robot.fk` and `Robot.param_jacobian` on 100,000 PUMA 560
configurations (the best of 7 runs), to hold against the library's own
per-pose time on as many random configurations (`cargo run --release -p
etalon-tests --example fk_per_pose`; interleave the two).

    python python/bench/fk.py
"""


import numpy as np

import etalon
from timing import best



robot = etalon.Robot.shipped("puma560")
lo, hi = robot.limits.T
Q = np.random.default_rng(1).uniform(lo, hi, size=(100_000, 6))  # degrees
Qsi = np.deg2rad(Q)
for name, call in [
    ("fk", lambda: robot.fk(Q)),
    ("fk, SI readings", lambda: robot.fk(Qsi, si=True)),
    ("param_jacobian", lambda: robot.param_jacobian(Q)),
]:
    t = best(call, 7)
    print(f"{name:>16}: {t * 1e9 / len(Q):7.1f} ns per pose ({t * 1e3:.1f} ms for {len(Q)})")
