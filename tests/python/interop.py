"""Checks the `irlf` command against an independent numpy implementation.

Builds a random MDP with scipy.sparse, writes it as an irlf bundle, runs
`irlf plan` and `irlf learn`, and compares the policy, the state-action
visitation and the feature expectations with numpy's, to 1e-9; then checks
that the learned weights' feature expectations match the demonstrations'.
"""
import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import scipy.sparse as sp


def soft_plan(P, r, S, A, h, with_values=False):
    """Time-indexed soft value iteration (eq. 18), V_{h+1} = 0: the policy
    (h, S, A), and its soft values (h, S) if asked. `r` is per state (S,)
    or per state-action (S*A,), rows s*A + a."""
    V = np.zeros(S)
    pi = np.zeros((h, S, A))
    values = np.zeros((h, S))
    R = r.reshape(S, A) if r.shape == (S * A,) and A > 1 else r[:, None]
    for t in reversed(range(h)):
        Q = R + (P @ V).reshape(S, A)
        m = Q.max(axis=1)
        V = m + np.log(np.exp(Q - m[:, None]).sum(axis=1))
        pi[t] = np.exp(Q - V[:, None])
        values[t] = V
    return (pi, values) if with_values else pi


def forward(P, pi, p0, S, A):
    """State-action visitation from p0 under pi_1..pi_h."""
    d = p0.copy()
    occ = np.zeros((S, A))
    for t in range(pi.shape[0]):
        sa = d[:, None] * pi[t]
        occ += sa
        d = P.T @ sa.reshape(-1)
    return occ


def random_transition(rng, S, A, succ):
    """A random CSR transition (S*A, S), rows s*A + a, each with `succ`
    distinct successors of random probabilities."""
    rows, cols, vals = [], [], []
    for row in range(S * A):
        nxt = rng.choice(S, size=succ, replace=False)
        p = rng.uniform(0.05, 1.0, size=succ)
        rows += [row] * succ
        cols += list(nxt)
        vals += list(p / p.sum())
    P = sp.csr_matrix((vals, (rows, cols)), shape=(S * A, S))
    P.sort_indices()
    return P


def run(cmd):
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"interop: FAIL: {' '.join(map(str, cmd))} exited {out.returncode}: {out.stderr}")
    return out.stdout


def check(name, got, want, tol):
    err = float(np.max(np.abs(np.asarray(got) - np.asarray(want))))
    status = "ok" if err <= tol else "FAIL"
    print(f"interop: {name}: max abs difference {err:.3e} (tolerance {tol:g}) {status}")
    if err > tol:
        sys.exit(f"interop: FAIL: {name}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--irlf", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    work = Path(args.work)
    rng = np.random.default_rng(2016)

    S, A, K, h, succ = 60, 4, 6, 8, 3
    P = random_transition(rng, S, A, succ)
    F = (rng.uniform(size=(S, K)) < 0.4).astype(np.float64)
    bundle = work / "bundle.npz"
    np.savez(
        bundle,
        n_states=np.int64(S),
        n_actions=np.int64(A),
        transition_indptr=P.indptr.astype(np.int32),
        transition_indices=P.indices.astype(np.int32),
        transition_data=P.data.astype(np.float64),
        features=F,
    )
    w = rng.normal(size=K)
    np.save(work / "w.npy", w)
    p0 = rng.uniform(size=S)
    p0 /= p0.sum()
    np.save(work / "start.npy", p0)

    # plan
    out = work / "plan.npz"
    run([args.irlf, "plan", bundle, "--weights", work / "w.npy", "--horizon", str(h), "--start", work / "start.npy", "--out", out, "--json", "--quiet"])
    got = np.load(out)
    pi = soft_plan(P, F @ w, S, A, h)
    occ = forward(P, pi, p0, S, A)
    check("plan: policy", got["policy"], pi, 1e-9)
    check("plan: state_action_visitation", got["state_action_visitation"], occ.reshape(-1), 1e-9)
    check("plan: feature_expectations", got["feature_expectations"], occ.sum(axis=1) @ F, 1e-9)

    # learn: demonstrations sampled from the soft-optimal policy of w.
    starts = rng.choice(S, size=300)
    demos = []
    for s0 in starts:
        s, states, actions = int(s0), [], []
        for t in range(h):
            a = int(rng.choice(A, p=pi[t, s] / pi[t, s].sum()))
            states.append(s)
            actions.append(a)
            row = P.getrow(s * A + a)
            s = int(rng.choice(row.indices, p=row.data / row.data.sum()))
        demos.append({"states": states, "actions": actions})
    (work / "demos.jsonl").write_text("\n".join(json.dumps(d) for d in demos) + "\n")
    learned = work / "learned.npz"
    run([args.irlf, "learn", bundle, "--success", work / "demos.jsonl", "--algo", "maxent", "--horizon", str(h),
         "--iterations", "3000", "--step", "0.3", "--tolerance", "1e-7", "--out", learned, "--quiet"])
    got = np.load(learned)
    w_hat = got["weights"]
    p_demo = np.bincount(starts, minlength=S) / len(starts)
    mu_tilde = np.zeros(K)
    for d in demos:
        mu_tilde += F[d["states"]].sum(axis=0)
    mu_tilde /= len(demos)
    occ_hat = forward(P, soft_plan(P, F @ w_hat, S, A, h), p_demo, S, A)
    mu_hat = occ_hat.sum(axis=1) @ F
    check("learn: policy of the learned weights", got["policy"], soft_plan(P, F @ w_hat, S, A, h), 1e-9)
    check("learn: feature_expectations vs numpy", got["feature_expectations"], mu_hat, 1e-9)
    check("learn: learned expectations match the demonstrations'", mu_hat, mu_tilde, 1e-5)
    summary = json.loads(learned.with_suffix(".json").read_text())
    print(f"interop: learn stopped: {summary['stop']} after {summary['iterations']} iterations")
    print("interop: 6 passed, 0 failed")


if __name__ == "__main__":
    main()
