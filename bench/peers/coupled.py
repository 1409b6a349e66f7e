"""The `paper-coupled` scenario written the way a careful Numba user would write it: the
coupled two-link robot (Spong's model, docs/spec.md §1), both joints' controllers in one loop
of explicit scalar code, the paper's variation, multisine disturbance at every RK4 stage,
4096-count encoders and the 50 Hz filtered difference. Checked against supertwist's metrics
and timed in the same run. Run through ./run.sh."""

import json
import math
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from numba import njit

from nominal import CENTERS, K_SLOPE, W0, metrics

TS, N, SUB = 1e-3, 20_000, 10
AMP, FREQ = math.radians(20.0), 0.1
A3, COUPLING, Q2_REF = 0.01875, 1.0, math.pi / 2
VARIATION = (-0.2, 0.2, 0.2, -0.2, 0.2)  # Jm, Bm, Jl, Bl, Ks
NOMINAL = ((0.0637, 4.5, 0.2304, 0.0704, 9.0), (0.0035, 0.5, 0.0107, 0.0282, 4.0))
# Multisine per joint: amplitudes and frequencies (Hz).
TONES = (((0.2, 0.5), (0.05, 3.7)), ((0.01, 0.5), (0.005, 1.7)))
COUNTS, CUTOFF = 4096, 50.0
# Per controller index, per joint: (kind, lambda1, lambda2, K, eta_w, eta_b, eta_c); kinds
# 0 sta, 1 rbf-smc, 2 rbf-sta, the i-th of both joints run together.
CONTROLLERS = [
    ((0, 50.0, 300.0, 0.0, 1.0, 1.0, 1.0), (0, 100.0, 350.0, 0.0, 1.0, 1.0, 1.0)),
    ((1, 0.0, 0.0, 15.0, 0.01, 0.001, 0.001), (1, 0.0, 0.0, 20.0, 0.001, 0.01, 0.01)),
    ((2, 1.0, 110.0, 0.0, 0.01, 0.001, 0.001), (2, 10.0, 110.0, 0.0, 0.001, 0.01, 0.01)),
]
NAMES = ["sta", "rbf-smc", "rbf-sta"]
ROUNDS = 11


def arrays():
    """The loop's inputs as arrays: true and nominal parameters, tones, gains."""
    true = np.array([[p * (1 + v) for p, v in zip(j, VARIATION)] for j in NOMINAL])
    nominal = np.array(NOMINAL)
    tones = np.array(TONES)  # joint, tone, (amplitude, frequency)
    return true, nominal, tones


@njit(cache=False, fastmath=False)
def deriv(x, tau, p, out):
    """The coupled robot: x = [θ1, θ1', q1, q1', θ2, θ2', q2, q2'], p the true parameters."""
    for i in range(2):
        o = 4 * i
        jm, bm, _, _, ks = p[i, 0], p[i, 1], p[i, 2], p[i, 3], p[i, 4]
        out[o] = x[o + 1]
        out[o + 1] = (tau[i] - bm * x[o + 1] - ks * (x[o] - x[o + 2])) / jm
        out[o + 2] = x[o + 3]
    q1d, q2, q2d = x[3], x[6], x[7]
    h = COUPLING * A3 * math.sin(q2)
    c1 = h * (-q2d * q1d - (q1d + q2d) * q2d)
    c2 = h * q1d * q1d
    r1 = -c1 - p[0, 3] * q1d - p[0, 4] * (x[2] - x[0])
    r2 = -c2 - p[1, 3] * q2d - p[1, 4] * (x[6] - x[4])
    j1, a2 = p[0, 2], p[1, 2]
    cq = math.cos(q2)
    m11 = j1 + COUPLING * 2.0 * A3 * (cq - math.cos(Q2_REF))
    m12 = COUPLING * (a2 + A3 * cq)
    det = m11 * a2 - m12 * m12
    out[3] = (a2 * r1 - m12 * r2) / det
    out[7] = (m11 * r2 - m12 * r1) / det


@njit(cache=False, fastmath=False)
def torque(u, tones, t, out):
    for i in range(2):
        d = 0.0
        for k in range(tones.shape[1]):
            d += tones[i, k, 0] * math.sin(2.0 * math.pi * tones[i, k, 1] * t)
        out[i] = u[i] + d


@njit(cache=False, fastmath=False)
def quantize(x, q):
    return math.copysign(math.floor(abs(x) / q + 0.5), x) * q


@njit(cache=False, fastmath=False)
def loop(true, nominal, tones, gains, w0, centers, e_log, z_log, u_log):
    """One coupled run: joint i's controller from gains[i]; logs [joint, sample]."""
    n = w0.shape[0]
    x = np.zeros(8)
    W = np.empty((2, n))
    b = np.empty((2, n))
    c0 = np.empty((2, n))
    c1 = np.empty((2, n))
    for i in range(2):
        W[i] = w0
        b[i] = 5.0
        c0[i] = centers
        c1[i] = centers
    v = np.zeros(2)
    a = math.exp(-2.0 * math.pi * CUTOFF * TS)
    q = 2.0 * math.pi / COUNTS
    prev = np.zeros(2)
    rate = np.zeros(2)
    u = np.zeros(2)
    tau = np.zeros(2)
    k1, k2, k3, k4, xs = np.zeros(8), np.zeros(8), np.zeros(8), np.zeros(8), np.zeros(8)
    h = TS / SUB
    for k in range(N):
        t = k * TS
        r = AMP if math.floor(2 * FREQ * t + 1e-9) % 2 == 0 else -AMP
        for i in range(2):
            o = 4 * i
            theta = quantize(x[o], q)
            phi = quantize(x[o + 2], q)
            if k > 0:
                rate[i] = a * rate[i] + (1.0 - a) * (theta - prev[i]) / TS
            prev[i] = theta
            kind, l1, l2, K = gains[i, 0], gains[i, 1], gains[i, 2], gains[i, 3]
            eta_w, eta_b, eta_c = gains[i, 4], gains[i, 5], gains[i, 6]
            jm, bm, ks = nominal[i, 0], nominal[i, 1], nominal[i, 4]
            e = r - theta
            ed = -rate[i]
            zeta = ed + K_SLOPE * e
            sz = 1.0 if zeta > 0 else (-1.0 if zeta < 0 else 0.0)
            if kind == 0:
                fn = (-ks * (theta - phi) - bm * rate[i]) / jm
                u[i] = jm * (-fn + K_SLOPE * ed + l1 * math.sqrt(abs(zeta)) * sz + v[i])
                v[i] += TS * l2 * sz
            else:
                f_hat = 0.0
                gw, gb, gc = TS / eta_w * zeta, TS / eta_b * zeta, TS / eta_c * zeta
                for j in range(n):
                    d0 = e - c0[i, j]
                    d1 = ed - c1[i, j]
                    d2 = d0 * d0 + d1 * d1
                    ib2 = 1.0 / (b[i, j] * b[i, j])
                    act = math.exp(-0.5 * d2 * ib2)
                    w_old = W[i, j]
                    f_hat += w_old * act
                    W[i, j] = w_old - gw * act
                    pull = w_old * act * ib2
                    bn = b[i, j] - gb * pull * d2 / b[i, j]
                    b[i, j] = bn if bn > 1e-3 else 1e-3
                    c0[i, j] -= gc * pull * d0
                    c1[i, j] -= gc * pull * d1
                sw = K * sz if kind == 1 else l1 * math.sqrt(abs(zeta)) * sz + v[i]
                u[i] = jm * (-f_hat + K_SLOPE * ed + sw)
                if kind == 2:
                    v[i] += TS * l2 * sz
            # The metrics are of the true state.
            e_true = r - x[o]
            e_log[i, k] = e_true
            z_log[i, k] = -x[o + 1] + K_SLOPE * e_true
            u_log[i, k] = u[i]
        for s in range(SUB):
            t0 = t + s * h
            torque(u, tones, t0, tau)
            deriv(x, tau, true, k1)
            torque(u, tones, t0 + 0.5 * h, tau)
            for j in range(8):
                xs[j] = x[j] + 0.5 * h * k1[j]
            deriv(xs, tau, true, k2)
            for j in range(8):
                xs[j] = x[j] + 0.5 * h * k2[j]
            deriv(xs, tau, true, k3)
            torque(u, tones, t0 + h, tau)
            for j in range(8):
                xs[j] = x[j] + h * k3[j]
            deriv(xs, tau, true, k4)
            for j in range(8):
                x[j] += h / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])


def main(supertwist):
    true, nominal, tones = arrays()
    logs = [np.empty((2, N)) for _ in range(3)]
    gains = np.array(CONTROLLERS[0])
    loop(true, nominal, tones, gains, W0, CENTERS, *logs)  # JIT warm-up
    peer = {}

    def numba_once():
        t0 = time.perf_counter()
        for c, g in enumerate(CONTROLLERS):
            logs = [np.empty((2, N)) for _ in range(3)]
            loop(true, nominal, tones, np.array(g), W0, CENTERS, *logs)
            for j in range(2):
                peer[(j + 1, NAMES[c])] = (logs[0][j], logs[1][j], logs[2][j])
        return time.perf_counter() - t0

    # The two taken in turn, ROUNDS times each, so that both see the same load from other
    # work on the machine; the median and the best of each.
    times, ours_times = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(ROUNDS):
            times.append(numba_once())
            t0 = time.perf_counter()
            subprocess.run([supertwist, "paper", "--scenario", "paper-coupled", "--metrics-only", "--out",
                            f"{tmp}/o", "--force"], check=True, stdout=subprocess.DEVNULL)
            ours_times.append(time.perf_counter() - t0)
        ours = json.load(open(f"{tmp}/o/metrics.json"))["runs"]
    peer = {k: metrics(*v) for k, v in peer.items()}
    mine = {(r["joint"], r["controller"]): r for r in ours}
    print("paper-coupled: metric agreement with supertwist (largest relative difference over the six runs):")
    for key in ["ise", "mse", "control_effort", "chattering_amplitude", "steady_state_error_deg", "sliding_sup"]:
        worst = max(abs(peer[k][key] - mine[k][key]) / max(abs(mine[k][key]), 1e-300) for k in peer)
        print(f"  numba  {key:24} {worst:.2e}")
    t_ours, t_numba = statistics.median(ours_times), statistics.median(times)
    best_ours, best_numba = min(ours_times), min(times)
    print(f"\ntimes for paper-coupled (3 coupled runs of both joints, 20 s at 1 kHz, 10 RK4 substeps),"
          f" {ROUNDS} rounds, taken in turn:")
    print(f"  supertwist process   median {t_ours * 1000:7.1f} ms   best {best_ours * 1000:7.1f} ms")
    print(f"  numba simulation     median {t_numba * 1000:7.1f} ms   best {best_numba * 1000:7.1f} ms")
    print(f"  ratio                median {t_numba / t_ours:7.1f}x     best {best_numba / best_ours:7.1f}x"
          " (numba's loop against supertwist's whole process)")
    json.dump({"supertwist process": t_ours, "numba simulation": t_numba,
               "supertwist process, best": best_ours, "numba simulation, best": best_numba},
              open("times-coupled.json", "w"), indent=1)

if __name__ == "__main__":
    main(sys.argv[1])
