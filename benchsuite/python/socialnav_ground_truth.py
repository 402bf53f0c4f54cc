"""The social-navigation domain from Python: time to generate and build it,
to learn its ground truth (MCE IRL on D and on F, the settings' iterations,
as `cargo xtask reproduce` does), and one plan and forward pass from D's
start distribution under `w^D*`, with the process's peak memory.

    python benchsuite/python/socialnav_ground_truth.py quick|full
"""

import resource
import sys
import time

import numpy as np

import irlf


def main():
    preset = sys.argv[1] if len(sys.argv) > 1 else "quick"
    t = time.perf_counter()
    nav = irlf.socialnav(preset)
    print(f"{nav!r}: generated and built in {time.perf_counter() - t:.1f} s", flush=True)
    t = time.perf_counter()
    w_d, w_f, info = nav.ground_truth(with_info=True)
    print(f"ground truth in {time.perf_counter() - t:.1f} s: {info}", flush=True)
    demos = nav.demonstrations()
    t = time.perf_counter()
    pol = nav.model.plan(w_d, horizon=nav.horizon)
    tp = time.perf_counter() - t
    t = time.perf_counter()
    mu = nav.model.feature_expectations(pol, demos.start)
    tf = time.perf_counter() - t
    gap = np.abs(mu - demos.feature_expectations).max()
    print(f"plan (h = {nav.horizon}, fresh buffers) {tp:.3f} s, forward pass {tf:.3f} s, "
          f"max |mu - mu~| under w_d {gap:.4f}")
    print(f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6:.2f} GB")


if __name__ == "__main__":
    main()
