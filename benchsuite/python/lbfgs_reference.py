"""SciPy's optimizers on the Factory's MCE IRL dual, against irlf's L-BFGS,
counting planner calls (one plan + forward pass per evaluation) to a
max-norm feature mismatch of 1e-6.

The setting is that of `cargo xtask bench --models convergence`: the
Factory (canonical), D's expert `W_D`, exact expert expectations from the
50 start states `xtask` draws with seed 2016 (listed below; the script
checks the expert expectations it computes against the ones that run
prints), h = 15, undiscounted. The dual is
`g(w) = sum_s P_D(s) V_1(s) - w . mu~` with gradient `mu_pi - mu~`, both
computed by irlf, so the optimizers differ only in where they evaluate.
Two runs with exact curvature (the Hessian by central differences, its
evaluations counted apart) bound what a better quasi-Newton method could
reach: Newton with the Hessian at every iterate, and BFGS given the exact
Hessian at w = 0. Writes JSON to `--out`.

    python benchsuite/python/lbfgs_reference.py --out benchsuite/runs/<run>/lbfgs_reference.json
"""

import argparse
import json

import numpy as np
import scipy
import scipy.optimize as so

import irlf

H = 15
TOL = 1e-6
# xtask's `random_starts(512, 2016)` (rand's `index::sample` on ChaCha8).
STARTS = [19, 263, 395, 186, 158, 174, 376, 10, 38, 207, 329, 494, 348, 511, 21, 292, 200, 319,
          212, 409, 306, 336, 213, 8, 237, 34, 100, 52, 501, 397, 400, 36, 103, 55, 218, 25,
          310, 349, 313, 23, 176, 226, 338, 418, 286, 116, 66, 450, 17, 80]
# The expert expectations `cargo xtask bench --models convergence` uses.
MU_XTASK = [8.712530690908471, 9.151110393521492, 8.548873155295507, 7.361613723095741,
            9.36944710855613]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    args = ap.parse_args()
    model, w_d, _ = irlf.builtin("factory")
    start = np.zeros(model.n_states)
    start[STARTS] = 1.0 / len(STARTS)
    mu_t = model.feature_expectations(model.plan(w_d, horizon=H), start)
    gap = float(np.abs(mu_t - MU_XTASK).max())
    assert gap < 1e-12, f"expert expectations differ from xtask's by {gap:e}"

    trace = []

    def dual(w):
        pol = model.plan(w, horizon=H)
        mu = model.feature_expectations(pol, start)
        g = mu - mu_t
        trace.append(float(np.abs(g).max()))
        return float(pol.values[0] @ start - w @ mu_t), g

    results = {}
    for name, method, opts in [
        ("scipy_lbfgsb_m10", "L-BFGS-B", dict(gtol=TOL, ftol=0.0, maxcor=10, maxls=20)),
        ("scipy_lbfgsb_m5", "L-BFGS-B", dict(gtol=TOL, ftol=0.0, maxcor=5, maxls=20)),
        ("scipy_bfgs", "BFGS", dict(gtol=TOL)),
        ("scipy_trust_constr", "trust-constr", dict(gtol=TOL)),
        ("scipy_cg", "CG", dict(gtol=TOL)),
    ]:
        trace.clear()
        so.minimize(dual, np.zeros(len(w_d)), jac=True, method=method, options=opts)
        # The first evaluation below the tolerance: what a stop on the
        # mismatch would have cost (scipy's own stopping tests differ).
        first = next((i + 1 for i, m in enumerate(trace) if m < TOL), None)
        results[name] = {"calls_to_tolerance": first, "mismatch_trace": list(trace)}
    # Exact curvature, as a bound on what any quasi-Newton method could
    # save: the Hessian of the dual by central differences of its gradient
    # (2K evaluations each, counted apart). Newton with a backtracking
    # (Armijo) line search recomputes it at every iterate; BFGS computes it
    # once, at w = 0, as its initial inverse-Hessian approximation.
    def hessian(w, e=1e-5):
        k = len(w)
        h = np.zeros((k, k))
        for j in range(k):
            d = np.zeros(k)
            d[j] = e
            h[:, j] = (dual(w + d)[1] - dual(w - d)[1]) / (2 * e)
        return (h + h.T) / 2

    def curvature_run(name, newton):
        trace.clear()
        w = np.zeros(len(w_d))
        f, g = dual(w)
        iterate_calls, hessian_calls = 1, 0
        iterates = [float(np.abs(g).max())]
        b = None
        for _ in range(100):
            if np.abs(g).max() < TOL:
                break
            if newton or b is None:
                n0 = len(trace)
                h = hessian(w)
                hessian_calls += len(trace) - n0
                b = np.linalg.inv(h)
            p = -b @ g
            t = 1.0
            while True:
                fn, gn = dual(w + t * p)
                iterate_calls += 1
                if fn <= f + 1e-4 * t * (g @ p):
                    break
                t *= 0.5
            s_, y = t * p, gn - g
            if not newton and s_ @ y > 1e-12:
                r = 1 / (s_ @ y)
                i = np.eye(len(w))
                b = (i - r * np.outer(s_, y)) @ b @ (i - r * np.outer(y, s_)) + r * np.outer(s_, s_)
            w, f, g = w + s_, fn, gn
            iterates.append(float(np.abs(g).max()))
        results[name] = {
            "calls_to_tolerance": iterate_calls,
            "iterate_mismatch": iterates,
            "hessian_calls": hessian_calls,
            "final_mismatch": float(np.abs(g).max()),
            "hessian_eigenvalues_at_solution": [float(x) for x in np.linalg.eigvalsh(hessian(w))],
        }

    curvature_run("newton_exact_hessian_every_iterate", True)
    curvature_run("bfgs_exact_initial_hessian", False)
    for opt in ["lbfgs", "fixed"]:
        fit = irlf.MaxEntIRL(horizon=H, learning_rate=0.08, max_iter=20_000, tol=TOL,
                             optimizer=opt).fit(model, irlf.Demonstrations(mu_t, start))
        h = fit.history_
        results[f"irlf_{opt}"] = {
            "calls_to_tolerance": int(h["planner_calls"][-1]),
            "mismatch_trace": [float(x) for x in h["feature_mismatch"]],
            "stop": str(fit.stop_),
        }
    for name, r in results.items():
        extra = f" (+ {r['hessian_calls']} for Hessians)" if "hessian_calls" in r else ""
        print(f"{name:36s} {r['calls_to_tolerance']} planner calls{extra} to a mismatch of {TOL:g}")
    out = {"tolerance": TOL, "horizon": H, "scipy": scipy.__version__, "results": results}
    if args.out:
        with open(args.out, "w") as f:
            json.dump(out, f, indent=1)
        print("wrote", args.out)


if __name__ == "__main__":
    main()
