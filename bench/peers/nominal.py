"""The `nominal` scenario written the way users of other tools would write it: plainly in
NumPy, and carefully in Numba (explicit scalar loops, no temporaries). Checked against
supertwist's metrics and timed in the same run as supertwist. Run through ./run.sh."""

import json
import math
import subprocess
import sys
import tempfile
import time

import numpy as np

try:
    from numba import njit
except ImportError:  # pragma: no cover
    njit = None

TS, N, SUB = 1e-3, 20_000, 10
AMP, FREQ = math.radians(20.0), 0.1
W0 = np.array([0.08147, 0.09058, 0.01270, 0.09134, 0.06324, 0.00975, 0.02785, 0.05469, 0.09575])
CENTERS = 0.4 * np.linspace(-1.0, 1.0, 9)
JOINTS = [
    # Jm, Bm, Jl, Bl, Ks; (kind, l1, l2, K, eta_w, eta_b, eta_c) for sta, rbf-smc, rbf-sta
    ((0.0637, 4.5, 0.2304, 0.0704, 9.0),
     [("sta", 50.0, 300.0, 0.0, 1.0, 1.0, 1.0), ("rbf-smc", 0.0, 0.0, 15.0, 0.01, 0.001, 0.001),
      ("rbf-sta", 1.0, 110.0, 0.0, 0.01, 0.001, 0.001)]),
    ((0.0035, 0.5, 0.0107, 0.0282, 4.0),
     [("sta", 100.0, 350.0, 0.0, 1.0, 1.0, 1.0), ("rbf-smc", 0.0, 0.0, 20.0, 0.001, 0.01, 0.01),
      ("rbf-sta", 10.0, 110.0, 0.0, 0.001, 0.01, 0.01)]),
]
KINDS = {"sta": 0, "rbf-smc": 1, "rbf-sta": 2}
K_SLOPE = 10.0


def sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


def simulate_numpy(p, kind, l1, l2, K, eta_w, eta_b, eta_c):
    """Plain NumPy: arrays for the state and the network, one sample at a time."""
    jm, bm, jl, bl, ks = p
    A = np.array([[0, 1, 0, 0], [-ks / jm, -bm / jm, ks / jm, 0], [0, 0, 0, 1], [ks / jl, 0, -ks / jl, -bl / jl]])
    B = np.array([0, 1 / jm, 0, 0])
    x = np.zeros(4)
    W, b, c = W0.copy(), np.full(9, 5.0), np.vstack([CENTERS, CENTERS])
    v = 0.0
    e_log, z_log, u_log = np.empty(N), np.empty(N), np.empty(N)
    h = TS / SUB
    for k in range(N):
        t = k * TS
        r = AMP if math.floor(2 * FREQ * t + 1e-9) % 2 == 0 else -AMP
        e, ed = r - x[0], -x[1]
        zeta = ed + K_SLOPE * e
        if kind == "sta":
            fn = (-ks * (x[0] - x[2]) - bm * x[1]) / jm
            u = jm * (-fn + K_SLOPE * ed + l1 * math.sqrt(abs(zeta)) * sign(zeta) + v)
            v += TS * l2 * sign(zeta)
        else:
            xin = np.array([e, ed])
            d = xin[:, None] - c
            d2 = (d * d).sum(axis=0)
            phi = np.exp(-d2 / (2 * b * b))
            f_hat = float(W @ phi)
            sw = K * sign(zeta) if kind == "rbf-smc" else l1 * math.sqrt(abs(zeta)) * sign(zeta) + v
            u = jm * (-f_hat + K_SLOPE * ed + sw)
            W_old = W.copy()
            W = W - TS / eta_w * zeta * phi
            b_new = b - TS / eta_b * zeta * W_old * phi * d2 / b**3
            c = c - TS / eta_c * zeta * W_old * phi * d / b**2
            b = np.maximum(b_new, 1e-3)
            if kind == "rbf-sta":
                v += TS * l2 * sign(zeta)
        e_log[k], z_log[k], u_log[k] = e, zeta, u
        for _ in range(SUB):
            k1 = A @ x + B * u
            k2 = A @ (x + 0.5 * h * k1) + B * u
            k3 = A @ (x + 0.5 * h * k2) + B * u
            k4 = A @ (x + h * k3) + B * u
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return e_log, z_log, u_log


def _numba_loop(jm, bm, jl, bl, ks, kind, l1, l2, K, eta_w, eta_b, eta_c, w0, centers, e_log, z_log, u_log):
    x0 = x1 = x2 = x3 = 0.0
    n = w0.shape[0]
    W = w0.copy()
    b = np.full(n, 5.0)
    c0 = centers.copy()
    c1 = centers.copy()
    v = 0.0
    h = TS / SUB
    for k in range(N):
        t = k * TS
        r = AMP if math.floor(2 * FREQ * t + 1e-9) % 2 == 0 else -AMP
        e = r - x0
        ed = -x1
        zeta = ed + K_SLOPE * e
        sz = 1.0 if zeta > 0 else (-1.0 if zeta < 0 else 0.0)
        if kind == 0:
            fn = (-ks * (x0 - x2) - bm * x1) / jm
            u = jm * (-fn + K_SLOPE * ed + l1 * math.sqrt(abs(zeta)) * sz + v)
            v += TS * l2 * sz
        else:
            f_hat = 0.0
            gw, gb, gc = TS / eta_w * zeta, TS / eta_b * zeta, TS / eta_c * zeta
            for j in range(n):
                d0 = e - c0[j]
                d1 = ed - c1[j]
                d2 = d0 * d0 + d1 * d1
                ib2 = 1.0 / (b[j] * b[j])
                phi = math.exp(-0.5 * d2 * ib2)
                w_old = W[j]
                f_hat += w_old * phi
                W[j] = w_old - gw * phi
                pull = w_old * phi * ib2
                bn = b[j] - gb * pull * d2 / b[j]
                b[j] = bn if bn > 1e-3 else 1e-3
                c0[j] -= gc * pull * d0
                c1[j] -= gc * pull * d1
            sw = K * sz if kind == 1 else l1 * math.sqrt(abs(zeta)) * sz + v
            u = jm * (-f_hat + K_SLOPE * ed + sw)
            if kind == 2:
                v += TS * l2 * sz
        e_log[k] = e
        z_log[k] = zeta
        u_log[k] = u
        for _ in range(SUB):
            a1 = x1
            b1 = (-ks * (x0 - x2) - bm * x1 + u) / jm
            c1_ = x3
            d1_ = (ks * (x0 - x2) - bl * x3) / jl
            y0, y1, y2, y3 = x0 + 0.5 * h * a1, x1 + 0.5 * h * b1, x2 + 0.5 * h * c1_, x3 + 0.5 * h * d1_
            a2, b2, c2, d2_ = y1, (-ks * (y0 - y2) - bm * y1 + u) / jm, y3, (ks * (y0 - y2) - bl * y3) / jl
            y0, y1, y2, y3 = x0 + 0.5 * h * a2, x1 + 0.5 * h * b2, x2 + 0.5 * h * c2, x3 + 0.5 * h * d2_
            a3, b3, c3, d3 = y1, (-ks * (y0 - y2) - bm * y1 + u) / jm, y3, (ks * (y0 - y2) - bl * y3) / jl
            y0, y1, y2, y3 = x0 + h * a3, x1 + h * b3, x2 + h * c3, x3 + h * d3
            a4, b4, c4, d4 = y1, (-ks * (y0 - y2) - bm * y1 + u) / jm, y3, (ks * (y0 - y2) - bl * y3) / jl
            x0 += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            x1 += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
            x2 += h / 6 * (c1_ + 2 * c2 + 2 * c3 + c4)
            x3 += h / 6 * (d1_ + 2 * d2_ + 2 * d3 + d4)


def metrics(e, zeta, u):
    """docs/spec.md §5's ise, mse, control_effort, chattering_amplitude, steady_state_error_deg, sliding_sup."""
    n = len(e)
    seg = np.floor(2 * FREQ * np.arange(n) * TS + 1e-9).astype(int)
    idx = []
    for s in np.unique(seg):
        where = np.nonzero(seg == s)[0]
        a, m = where[0], len(where)
        idx.extend(range(a + m // 2, a + m))
    idx = np.array(idx)
    m = round(0.01 / TS)
    hf = np.array([u[k] - u[max(0, k - m):min(n, k + m + 1)].mean() for k in idx])
    ise = float((e * e).sum() * TS)
    return {
        "ise": ise,
        "mse": ise / (n * TS),
        "control_effort": float((u * u).sum() * TS),
        "chattering_amplitude": float((np.percentile(hf, 99) - np.percentile(hf, 1)) / 2),
        "steady_state_error_deg": float(np.degrees(np.abs(e[idx]).mean())),
        "sliding_sup": float(np.abs(zeta[idx]).max()),
    }


def runs():
    for j, (p, ctrls) in enumerate(JOINTS):
        for (kind, l1, l2, K, ew, eb, ec) in ctrls:
            yield j + 1, kind, p, (l1, l2, K, ew, eb, ec)


def main(supertwist, skip_numpy=False):
    results = {}
    # supertwist: the whole process, median of 7, metrics only.
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(7):
            t0 = time.perf_counter()
            subprocess.run([supertwist, "paper", "--scenario", "nominal", "--metrics-only", "--out", f"{tmp}/o", "--force"],
                           check=True, stdout=subprocess.DEVNULL)
            times.append(time.perf_counter() - t0)
        ours = json.load(open(f"{tmp}/o/metrics.json"))["runs"]
    results["supertwist process"] = sorted(times)[3]
    mine = {(r["joint"], r["controller"]): r for r in ours}

    if njit is not None:
        loop = njit(cache=False, fastmath=False)(_numba_loop)
        logs = [np.empty(N) for _ in range(3)]
        loop(*JOINTS[0][0], 0, 50.0, 300.0, 0.0, 1.0, 1.0, 1.0, W0, CENTERS, *logs)  # JIT warm-up
        numba_metrics = {}
        t_numba = []
        for _ in range(5):
            t0 = time.perf_counter()
            for joint, kind, p, g in runs():
                e, z, u = (np.empty(N) for _ in range(3))
                loop(*p, KINDS[kind], *g, W0, CENTERS, e, z, u)
                numba_metrics[(joint, kind)] = (e, z, u)
            t_numba.append(time.perf_counter() - t0)
        results["numba simulation"] = sorted(t_numba)[2]
        numba_metrics = {k: metrics(*v) for k, v in numba_metrics.items()}
        # Throughput on randomized plants (each of the five parameters within ±20 %), the
        # six controllers of a run per plant pair, one core.
        rng = np.random.default_rng(1)
        plants = 16
        e, z, u = (np.empty(N) for _ in range(3))
        t0 = time.perf_counter()
        for _ in range(plants):
            for joint, kind, p, g in runs():
                varied = tuple(x * (1 + rng.uniform(-0.2, 0.2)) for x in p)
                loop(*varied, KINDS[kind], *g, W0, CENTERS, e, z, u)
        numba_rate = plants / (time.perf_counter() - t0)
    numpy_metrics = {}
    if not skip_numpy:
        t0 = time.perf_counter()
        for joint, kind, p, g in runs():
            numpy_metrics[(joint, kind)] = metrics(*simulate_numpy(p, kind, *g))
        results["numpy simulation"] = time.perf_counter() - t0

    print("metric agreement with supertwist (largest relative difference over the six runs):")
    peers = ([("numpy", numpy_metrics)] if numpy_metrics else []) + ([("numba", numba_metrics)] if njit else [])
    for name, peer in peers:
        for key in ["ise", "mse", "control_effort", "chattering_amplitude", "steady_state_error_deg", "sliding_sup"]:
            worst = max(abs(peer[k][key] - mine[k][key]) / max(abs(mine[k][key]), 1e-300) for k in peer)
            print(f"  {name:6} {key:24} {worst:.2e}")
    if njit is not None:
        with tempfile.TemporaryDirectory() as tmp:
            out = subprocess.run([supertwist, "study", "paper-robustness", "--runs", "400", "--jobs", "1",
                                  "--out", f"{tmp}/s"], check=True, capture_output=True, text=True).stdout
        ours_rate = float(out.rsplit("(", 1)[1].split(" runs/s")[0])
        print("\nrandomized runs (2 joints x 3 controllers x 20 s at 1 kHz), one core:")
        print(f"  numba, nominal loop on ±20 % plants   {numba_rate:7.1f} runs/s")
        print(f"  supertwist study paper-robustness     {ours_rate:7.1f} runs/s   {ours_rate / numba_rate:5.1f}x numba "
              "(with encoder and random disturbance, which the numba loop leaves out)")
        results["numba runs per second"] = numba_rate
        results["supertwist study runs per second"] = ours_rate
    base = results["supertwist process"]
    print("\ntimes for the whole nominal scenario (6 runs x 20 s at 1 kHz, 10 RK4 substeps):")
    for k, v in results.items():
        if "per second" not in k:
            print(f"  {k:20} {v * 1000:9.1f} ms   {v / base:6.1f}x supertwist's whole process")
    json.dump({k: v for k, v in results.items()}, open("times.json", "w"), indent=1)


if __name__ == "__main__":
    main(sys.argv[1], skip_numpy="--skip-numpy" in sys.argv)
