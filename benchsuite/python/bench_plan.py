"""One plan + forward pass from Python: irlf against the same work in
NumPy/SciPy, side by side in one run, and the Python call overhead.

The model is the core benchmark's kind (9 actions, 4 successors within
+-1024 states, 1,401 sparse binary state features with 8 active per state,
h = 15), built once with NumPy/SciPy outside the timings and handed to both.
Timed: the time-indexed soft value iteration (eq. 18) and the forward pass
from a uniform start to the feature expectations (eq. 6); irlf on the
machine's threads (rayon), NumPy/SciPy as they come. irlf is timed twice:
as a loop calls it (the model writes each plan into the buffers of the
policy dropped before it) and fresh (`model.release_memory()` first, so the
policy's `h x S x A` values come new from the system, as on a first call).
Each timing is the fastest of `--rounds`, the three interleaved. Writes JSON
to `--out`.

    python benchsuite/python/bench_plan.py --out benchsuite/runs/<run>/python.json
"""

import argparse
import json
import os
import platform
import time

import numpy as np
import scipy
import scipy.sparse as sp

import irlf

A, SUCC, K, ACTIVE, WINDOW, H = 9, 4, 1401, 8, 1024, 15


def build(S, seed):
    rng = np.random.default_rng(seed)
    rows = np.repeat(np.arange(S * A), SUCC)
    src = rows // A
    cols = (src + rng.integers(-WINDOW, WINDOW + 1, size=rows.size)) % S
    P = sp.csr_matrix((rng.uniform(0.05, 1.0, size=rows.size), (rows, cols)), shape=(S * A, S))
    P.sum_duplicates()
    P.sort_indices()
    sums = np.add.reduceat(P.data, P.indptr[:-1])
    P.data /= np.repeat(sums, np.diff(P.indptr))
    frows = np.repeat(np.arange(S), ACTIVE)
    F = sp.csr_matrix((np.ones(frows.size), (frows, rng.integers(0, K, size=frows.size))), shape=(S, K))
    F.sum_duplicates()
    F.data[:] = 1.0
    w = ((np.arange(K) * 37 % 101) / 101 - 0.5) * 0.2
    return P, F, w


def numpy_plan_forward(P, PT, F, w, start, S):
    """The same computation in NumPy/SciPy."""
    r = F @ w
    V = np.zeros(S)
    pi = np.empty((H, S, A))
    for t in reversed(range(H)):
        Q = r[:, None] + (P @ V).reshape(S, A)
        m = Q.max(axis=1)
        E = np.exp(Q - m[:, None])
        z = E.sum(axis=1)
        V = m + np.log(z)
        pi[t] = E / z[:, None]
    d = start.copy()
    occ = np.zeros(S)
    for t in range(H):
        sa = d[:, None] * pi[t]
        occ += d
        d = PT @ sa.reshape(-1)
    return F.T @ occ


def irlf_plan_forward(model, w, start):
    pol = model.plan(w, horizon=H)
    return model.feature_expectations(pol, start)


def timed(f, rounds):
    best, out = float("inf"), None
    for _ in range(rounds):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return best, out


def host():
    """The CPU the timings come from (Linux; empty where unreadable): its
    model name, the vector extensions the kernels choose between, the size
    of its last-level cache."""
    info = {"cpu": "", "avx2": False, "avx512f": False, "fma": False, "l3": ""}
    try:
        with open("/proc/cpuinfo") as f:
            text = f.read()
        for line in text.splitlines():
            if line.startswith("model name") and not info["cpu"]:
                info["cpu"] = line.split(":", 1)[1].strip()
            if line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
                for name in ("avx2", "avx512f", "fma"):
                    info[name] = name in flags
                break
        with open("/sys/devices/system/cpu/cpu0/cache/index3/size") as f:
            info["l3"] = f.read().strip()
    except OSError:
        pass
    return info


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="10000,100000,837808")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=2016)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    report = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "cpus": os.cpu_count(),
        "host": host(),
        "horizon": H,
        "models": {},
    }
    h = report["host"]
    print(f"host: {h['cpu'] or 'unknown CPU'}, {os.cpu_count()} CPUs, L3 {h['l3'] or '?'}, "
          f"avx2 {h['avx2']}, avx512f {h['avx512f']}, fma {h['fma']}", flush=True)
    for S in [int(x) for x in args.sizes.split(",")]:
        P, F, w = build(S, args.seed)
        PT = P.T.tocsr()
        model = irlf.Model(P, F, n_actions=A)
        start = np.full(S, 1.0 / S)
        def fresh():
            model.release_memory()
            return irlf_plan_forward(model, w, start)

        t_irlf, t_fresh, t_np = [], [], []
        irlf_plan_forward(model, w, start)  # leaves a dropped policy's buffers
        for _ in range(args.rounds):
            t, mu_i = timed(lambda: irlf_plan_forward(model, w, start), 1)
            t_irlf.append(t)
            t, mu_f = timed(fresh, 1)
            t_fresh.append(t)
            t, mu_n = timed(lambda: numpy_plan_forward(P, PT, F, w, start, S), 1)
            t_np.append(t)
        assert np.array_equal(mu_i, mu_f)
        diff = float(np.max(np.abs(mu_i - mu_n)) / np.max(np.abs(mu_n)))
        row = {
            "n_states": S,
            "nnz": int(P.nnz),
            "irlf_s": min(t_irlf),
            "irlf_fresh_s": min(t_fresh),
            "numpy_scipy_s": min(t_np),
            "speedup": min(t_np) / min(t_irlf),
            "speedup_fresh": min(t_np) / min(t_fresh),
            "max_relative_difference_of_mu": diff,
        }
        report["models"][str(S)] = row
        print(f"{S:>8} states: irlf {row['irlf_s']:.3f} s (fresh {row['irlf_fresh_s']:.3f} s), "
              f"numpy/scipy {row['numpy_scipy_s']:.3f} s, {row['speedup']:.1f}x "
              f"(fresh {row['speedup_fresh']:.1f}x; mu agrees to {diff:.1e})", flush=True)
        del P, PT, F, model
    # The call overhead: a 2-state model, h = 1.
    tiny = irlf.Model(np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [0.0, 1.0]]), np.eye(2), n_actions=2)
    wt = np.zeros(2)
    n = 20000
    t0 = time.perf_counter()
    for _ in range(n):
        tiny.plan(wt, horizon=1)
    per_call = (time.perf_counter() - t0) / n
    report["tiny_plan_call_s"] = per_call
    print(f"call overhead: tiny.plan(w, horizon=1) in {per_call * 1e6:.1f} us")
    if args.out:
        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        with open(args.out, "w") as f:
            json.dump(report, f, indent=2)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
