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
Writes JSON to `--out`.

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
        print(f"{name:20s} {r['calls_to_tolerance']} planner calls to a mismatch of {TOL:g}")
    out = {"tolerance": TOL, "horizon": H, "scipy": scipy.__version__, "results": results}
    if args.out:
        with open(args.out, "w") as f:
            json.dump(out, f, indent=1)
        print("wrote", args.out)


if __name__ == "__main__":
    main()
