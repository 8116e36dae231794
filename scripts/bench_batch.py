"""BatchController throughput: leg-ticks per second on one core.

    .venv/bin/python scripts/bench_batch.py [--n 1024] [--dt 0.02] [--seconds 5]

Each call steps n controllers (6 legs each) by dt; prints the median over repeated calls.
"""

from __future__ import annotations

import argparse
import statistics
import time

from hexapod_env import BatchController


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--n", type=int, default=1024)
    p.add_argument("--dt", type=float, default=0.02)
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--integrator", default="rk4")
    a = p.parse_args()
    batch = BatchController(a.n, integrator=a.integrator)
    batch.set_command(gait="tripod", step_size=0.05, step_height=0.03, frequency=1.5, turn=0.1)
    for _ in range(20):
        batch.step(a.dt)
    times = []
    end = time.perf_counter() + a.seconds
    while time.perf_counter() < end:
        t0 = time.perf_counter()
        batch.step(a.dt)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    rate = a.n * 6 / med
    print(
        f"n={a.n} dt={a.dt} integrator={a.integrator}: median {med * 1e3:.3f} ms per call, "
        f"{med / a.n * 1e6:.2f} us per controller tick, {rate / 1e6:.2f} M leg-ticks/s "
        f"({len(times)} calls)"
    )


if __name__ == "__main__":
    main()
