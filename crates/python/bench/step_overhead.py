"""What a Python loop around `step()` costs per sample, and `run` against the command line.

    python crates/python/bench/step_overhead.py [path/to/supertwist]

Medians of 7 repetitions, each of 100 000 samples (a loop that only steps, the measurements
precomputed as Python floats, as a simulation written in Python would hand them over)."""

import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import supertwist


def per_sample(controller, n=100_000, repeat=7):
    rng = np.random.default_rng(0)
    ys = [(float(a), float(b), float(c)) for a, b, c in rng.normal(0, 0.1, size=(n, 3))]
    times = []
    for _ in range(repeat):
        controller.reset()
        step = controller.step
        t0 = time.perf_counter()
        for theta, theta_dot, phi in ys:
            step(0.2, theta, theta_dot, phi)
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times)


def empty_loop(n=100_000, repeat=7):
    ys = [(0.1, 0.2, 0.3)] * n
    times = []
    for _ in range(repeat):
        f = lambda r, a, b, c: 0.0  # noqa: E731
        t0 = time.perf_counter()
        for theta, theta_dot, phi in ys:
            f(0.2, theta, theta_dot, phi)
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times)


def main(cli=None):
    sta = supertwist.Sta(lambda1=50.0, lambda2=300.0)
    rbf = supertwist.RbfSta(lambda1=1.0, lambda2=110.0, eta_w=0.01, eta_b=0.001, eta_c=0.001, weights=[0.05] * 9)
    print("a Python loop around step(), per sample (median of 7 × 100 000):")
    print(f"  Sta.step      {per_sample(sta) * 1e9:7.0f} ns")
    print(f"  RbfSta.step   {per_sample(rbf) * 1e9:7.0f} ns")
    print(f"  the same loop calling a Python function that returns 0.0: {empty_loop() * 1e9:7.0f} ns")
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        supertwist.run("nominal", trajectories=False, progress=False)
        times.append(time.perf_counter() - t0)
    print(f"\nsupertwist.run('nominal', trajectories=False): {statistics.median(times) * 1e3:7.1f} ms")
    if cli:
        times = []
        with tempfile.TemporaryDirectory() as tmp:
            for _ in range(7):
                t0 = time.perf_counter()
                subprocess.run([cli, "paper", "--scenario", "nominal", "--metrics-only", "--out", f"{tmp}/o", "--force"],
                               check=True, stdout=subprocess.DEVNULL)
                times.append(time.perf_counter() - t0)
        print(f"supertwist paper --scenario nominal --metrics-only (whole process): {statistics.median(times) * 1e3:7.1f} ms")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
