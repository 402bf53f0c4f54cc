"""The Python package against an independent NumPy implementation, and its
contract: SciPy and NumPy inputs, dtype conversion, typed errors, no copies
of the policy, the GIL released, callbacks and Ctrl-C."""

import _thread
import contextlib
import pathlib
import sys
import threading
import time

import numpy as np
import pytest
import scipy.sparse as sp

import irlf

# The independent NumPy implementation shared with the command's interop test.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[3] / "tests" / "python"))
from interop import forward, random_transition, soft_plan as _soft_plan  # noqa: E402


def soft_plan(P, r, S, A, h):
    return _soft_plan(P, r, S, A, h, with_values=True)


def random_mdp(S=40, A=3, K=5, seed=0, succ=3):
    rng = np.random.default_rng(seed)
    P = random_transition(rng, S, A, succ)
    F = (rng.uniform(size=(S, K)) < 0.4).astype(np.float64)
    F[:, 0] = 1.0 - F[:, 1]
    return P, F


@pytest.fixture(scope="module")
def mdp():
    P, F = random_mdp()
    return P, F, irlf.Model(P, F, n_actions=3)


def test_plan_and_expectations_agree_with_numpy(mdp):
    P, F, model = mdp
    S, A, K = 40, 3, 5
    assert (model.n_states, model.n_actions, model.n_features) == (S, A, K)
    w = np.array([0.5, -1.0, 0.25, 1.0, -0.5])
    pol = model.plan(w, horizon=12)
    pi, values = soft_plan(P, F @ w, S, A, 12)
    assert pol.probs.shape == (12, S, A) and pol.values.shape == (12, S)
    np.testing.assert_allclose(pol.probs, pi, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pol.values, values, rtol=1e-12, atol=1e-12)
    start = np.zeros(S)
    start[[0, 5, 9]] = 1 / 3
    occ = forward(P, pi, start, S, A)
    np.testing.assert_allclose(model.visitation(pol, start), occ.reshape(-1), atol=1e-12)
    mu = model.feature_expectations(pol, start)
    np.testing.assert_allclose(mu, occ.sum(axis=1) @ F, rtol=1e-12, atol=1e-12)
    # Several starts at once: one row each.
    both = np.stack([start, np.full(S, 1 / S)])
    mus = model.feature_expectations(pol, both)
    assert mus.shape == (2, K)
    np.testing.assert_array_equal(mus[0], mu)


def test_policy_arrays_are_views_of_the_policy_not_copies(mdp):
    _, _, model = mdp
    pol = model.plan(np.zeros(5), horizon=4)
    a, b = pol.probs, pol.probs
    assert not a.flags.owndata and not a.flags.writeable
    assert np.shares_memory(a, b)
    with pytest.raises(ValueError):
        a[0, 0, 0] = 1.0
    # Nor can the flag be set back: the array's base is the policy object,
    # which exposes no writeable buffer.
    with pytest.raises(ValueError):
        a.setflags(write=True)
    with pytest.raises(ValueError):
        pol.values.setflags(write=True)
    del pol
    # The array keeps the policy alive.
    assert np.allclose(a.sum(axis=2), 1.0)
    stationary = model.plan(np.zeros(5), horizon=30, discount=0.9, stationary=True)
    assert stationary.probs.shape == (40, 3) and stationary.values.shape == (40,)
    assert stationary.stationary


def test_a_dropped_policys_buffers_serve_the_next_plan_and_only_then():
    import gc

    P, F = random_mdp(S=30, A=2, K=3, seed=7)
    model = irlf.Model(P, F, n_actions=2)
    w1, w2 = np.array([1.0, -0.5, 0.2]), np.array([-1.0, 0.3, 0.8])
    fresh1 = model.plan(w1, horizon=6).probs.copy()
    gc.collect()
    assert model.spare_bytes >= fresh1.nbytes
    # A policy still referenced, if only by an array, keeps its buffers.
    p1 = model.plan(w1, horizon=6)
    assert model.spare_bytes == 0
    view = p1.probs
    del p1
    gc.collect()
    assert model.spare_bytes == 0
    p2 = model.plan(w2, horizon=6)
    np.testing.assert_array_equal(view, fresh1)
    # Once the array is gone the buffers return; a plan into them has the
    # bits of a plan into fresh memory, values included.
    del view
    gc.collect()
    assert model.spare_bytes > 0
    p3 = model.plan(w1, horizon=6)
    assert model.spare_bytes == 0
    np.testing.assert_array_equal(p3.probs, fresh1)
    pi, values = soft_plan(P, F @ w1, 30, 2, 6)
    np.testing.assert_allclose(p3.values, values, rtol=1e-12, atol=1e-12)
    assert not np.shares_memory(p3.probs, p2.probs)
    # Another horizon does not take them; release_memory frees them.
    del p3
    gc.collect()
    kept = model.spare_bytes
    assert kept > 0
    p4 = model.plan(w1, horizon=4)
    assert model.spare_bytes == kept and p4.probs.shape == (4, 30, 2)
    model.release_memory()
    assert model.spare_bytes == 0


def test_the_kept_forward_workspace_gives_the_bits_of_a_fresh_one():
    # The workspace's scatter buffers are zeroed only where the last pass
    # wrote; a pass of another policy, another start count or another
    # granularity in between must leave no trace.
    P, F = random_mdp(S=40, A=3, K=4, seed=11)
    model = irlf.Model(P, F, n_actions=3)
    rng = np.random.default_rng(3)
    pol_a = model.plan(rng.normal(size=4), horizon=7)
    pol_b = model.plan(rng.normal(size=4), horizon=9)
    start = rng.dirichlet(np.ones(40))
    starts = rng.dirichlet(np.ones(40), size=3)
    model.release_memory()
    fresh = model.feature_expectations(pol_a, start)
    assert model.spare_bytes > 0
    model.feature_expectations(pol_b, starts)
    model.visitation(pol_b, starts[:2])
    again = model.feature_expectations(pol_a, start)
    np.testing.assert_array_equal(again, fresh)
    model.release_memory()
    assert model.spare_bytes == 0
    fresh_many = model.feature_expectations(pol_b, starts)
    model.feature_expectations(pol_a, start)
    np.testing.assert_array_equal(model.feature_expectations(pol_b, starts), fresh_many)


def test_input_forms_and_exact_dtype_conversion(mdp):
    P, F, model = mdp
    w = np.array([0.5, -1.0, 0.25, 1.0, -0.5])
    want = model.plan(w, horizon=5).probs
    P32 = sp.csr_matrix(
        (P.data.astype(np.float32).astype(np.float64), P.indices.astype(np.int32),
         P.indptr.astype(np.int32)), shape=P.shape)
    forms = [
        irlf.Model(P.tocoo(), F, n_actions=3),
        irlf.Model(P.tocsc(), sp.csr_matrix(F), n_actions=3),
        irlf.Model(sp.csr_array(P), F.astype(np.int64), n_actions=3),
        irlf.Model(P.toarray(), F, n_actions=3),
        irlf.Model(P.toarray().reshape(40, 3, 40), F),
    ]
    for m in forms:
        np.testing.assert_array_equal(m.plan(w, horizon=5).probs, want)
    # float32 data converts exactly (rows renormalised beforehand here).
    P32.data = P32.data / np.repeat(np.add.reduceat(P32.data, P32.indptr[:-1]), np.diff(P32.indptr))
    irlf.Model(P32, F.astype(np.float32), n_actions=3)
    # Weights as a list, int32 trajectories.
    model.plan([0.5, -1, 0.25, 1, -0.5], horizon=5)
    states = np.zeros((4, 5), dtype=np.int32)
    actions = np.ones((4, 5), dtype=np.uint8)
    d = irlf.Demonstrations.from_trajectories(model, states, actions, check=False)
    assert d.feature_expectations.shape == (5,)


def test_errors_are_irlf_errors_with_the_rust_message(mdp):
    P, F, model = mdp
    bad = P.copy().tolil()
    bad[4, :] = 0
    bad[4, 7] = 0.5
    with pytest.raises(irlf.ModelError, match=r"row \(state 1, action 1\) sums to 0.5"):
        irlf.Model(bad.tocsr(), F, n_actions=3)
    assert issubclass(irlf.Error, ValueError)
    assert issubclass(irlf.ModelError, irlf.Error) and issubclass(irlf.ConfigError, irlf.Error)
    with pytest.raises(irlf.Error, match="features: expected a float array, got dtype complex128"):
        irlf.Model(P, F.astype(np.complex128), n_actions=3)
    with pytest.raises(irlf.Error, match="states: expected an integer array"):
        irlf.Demonstrations.from_trajectories(model, np.zeros((2, 3)), np.zeros((2, 3), dtype=int))
    with pytest.raises(irlf.ModelError, match="weights"):
        model.plan(np.zeros(4), horizon=3)
    with pytest.raises(irlf.ModelError, match="not finite"):
        model.plan([np.nan, 0, 0, 0, 0], horizon=3)
    with pytest.raises(irlf.ConfigError, match="horizon"):
        model.plan(np.zeros(5), horizon=0)
    with pytest.raises(irlf.ModelError, match="state 40 out of range|40"):
        irlf.Demonstrations.from_trajectories(model, [[40, 0]], [[0, 0]])
    with pytest.raises(irlf.Error, match="-1"):
        irlf.Demonstrations.from_trajectories(model, [[-1, 0]], [[0, 0]])
    with pytest.raises(irlf.ModelError, match="start"):
        model.feature_expectations(model.plan(np.zeros(5), horizon=2), np.ones(40))
    with pytest.raises(irlf.ConfigError, match="optimizer"):
        irlf.MaxEntIRL(horizon=3, optimizer="sgd").fit(
            model, irlf.Demonstrations(np.zeros(5), np.full(40, 1 / 40)))
    with pytest.raises(irlf.ConfigError, match="lbfgs"):
        d = irlf.Demonstrations(np.zeros(5), np.full(40, 1 / 40))
        irlf.IRLF(horizon=3, optimizer="lbfgs").fit(model, d, d)
    with pytest.raises(irlf.ModelError, match="too large|allocate"):
        model.plan(np.zeros(5), horizon=1 << 44)


def expert(model, w, start, h):
    return irlf.Demonstrations(model.feature_expectations(model.plan(w, horizon=h), start), start)


def test_maxent_irl_recovers_the_experts_expectations(mdp):
    _, _, model = mdp
    start = np.full(40, 1 / 40)
    demos = expert(model, np.array([1.0, -1.0, 0.5, 0.0, -0.5]), start, 8)
    lbfgs = irlf.MaxEntIRL(horizon=8, optimizer="lbfgs", max_iter=500, tol=1e-9).fit(model, demos)
    assert lbfgs.stop_.startswith("converged"), lbfgs.stop_
    assert lbfgs.history_["feature_mismatch"][-1] < 1e-9
    assert lbfgs.history_["planner_calls"][-1] >= lbfgs.n_iter_
    assert np.all(np.diff(lbfgs.history_["dual"]) <= 1e-9)
    fixed = irlf.MaxEntIRL(horizon=8, learning_rate=0.1, max_iter=20).fit(model, demos)
    assert fixed.n_iter_ == 20 and fixed.history_["weights"].shape == (20, 5)
    # The best iterate by gradient is returned, and says which it was.
    assert fixed.best_iter_ == int(np.argmin(fixed.history_["gradient_max"]))
    assert fixed.returned_iter_ == fixed.best_iter_ and fixed.failure_ is None
    np.testing.assert_array_equal(fixed.weights_, fixed.history_["weights"][fixed.best_iter_])
    last = irlf.MaxEntIRL(horizon=8, learning_rate=0.1, max_iter=20, return_last=True).fit(model, demos)
    assert last.returned_iter_ == 19
    np.testing.assert_array_equal(last.weights_, last.history_["weights"][-1])
    # The learned policy reproduces mu~.
    mu = model.feature_expectations(lbfgs.policy_, start)
    np.testing.assert_allclose(mu, demos.feature_expectations, atol=1e-8)


def test_irlf_fixed_and_annealed_lambda(mdp):
    _, _, model = mdp
    start = np.full(40, 1 / 40)
    d = expert(model, np.array([1.0, -1.0, 0.5, 0.0, -0.5]), start, 6)
    f = expert(model, np.array([-1.0, 1.0, 0.0, 0.5, 0.5]), start, 6)
    fixed = irlf.IRLF(horizon=6, max_iter=15, lam=1 / 0.9).fit(model, d, f)
    assert fixed.weights_failure_.shape == (5,)
    np.testing.assert_allclose(fixed.history_["lambda"], 1 / 0.9)
    annealed = irlf.IRLF(horizon=6, max_iter=15, lam=irlf.Annealed(5.0, 0.96, 1 / 0.7)).fit(model, d, f)
    lam = annealed.history_["lambda"]
    assert lam[0] == 5.0 and np.all(np.diff(lam) <= 0) and lam.min() >= 1 / 0.7
    # w^F is eq. (38) of the previous iteration's policy: with infinite lambda
    # it is zero and IRLF is MCE IRL exactly.
    inf = irlf.IRLF(horizon=6, max_iter=10, lam=float("inf")).fit(model, d, f)
    mce = irlf.MaxEntIRL(horizon=6, max_iter=10).fit(model, d)
    np.testing.assert_array_equal(inf.weights_, mce.weights_)
    assert not inf.weights_failure_.any()


def test_irlf_with_kinds_of_failure(mdp):
    _, _, model = mdp
    start = np.full(40, 1 / 40)
    d = expert(model, np.array([1.0, -1.0, 0.5, 0.0, -0.5]), start, 6)
    f = expert(model, np.array([-1.0, 1.0, 0.0, 0.5, 0.5]), start, 6)
    g = expert(model, np.array([0.5, 0.5, -1.0, -0.5, 0.0]), start, 6)
    one = irlf.IRLF(horizon=6, max_iter=12).fit(model, d, f)
    # One kind in a list is the pooled fit, bit for bit, reported by name.
    listed = irlf.IRLF(horizon=6, max_iter=12).fit(model, d, [f])
    np.testing.assert_array_equal(listed.weights_, one.weights_)
    np.testing.assert_array_equal(listed.weights_failure_[0], one.weights_failure_)
    np.testing.assert_array_equal(listed.history_["weights_failure"][0],
                                  one.history_["weights_failure"])
    # Two kinds by name, each with its own schedule.
    lam = {"hit": 2.0, "block": irlf.Annealed(5.0, 0.9, 1.5)}
    both = irlf.IRLF(horizon=6, max_iter=12, lam=lam).fit(model, d, {"hit": f, "block": g})
    assert set(both.weights_failure_) == {"hit", "block"}
    kinds = both.history_["failure_kinds"]
    np.testing.assert_array_equal(kinds["hit"]["lambda"], 2.0)
    assert kinds["block"]["lambda"][0] == 5.0 and kinds["block"]["lambda"].min() >= 1.5
    wf = both.history_["weights_failure"]["hit"]
    np.testing.assert_allclose(kinds["hit"]["weights_norm"], np.linalg.norm(wf, axis=1), rtol=1e-15)
    np.testing.assert_array_equal(
        both.planning_weights_, both.weights_ + both.weights_failure_["hit"] + both.weights_failure_["block"])
    # Two copies of one set at twice lambda follow the pooled fit at lambda.
    twice = irlf.IRLF(horizon=6, max_iter=12, lam=2 / 0.9).fit(model, d, {"a": f, "b": f})
    np.testing.assert_allclose(twice.weights_, one.weights_, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(twice.weights_failure_["a"] + twice.weights_failure_["b"],
                               one.weights_failure_, rtol=1e-9, atol=1e-12)
    # A dict of schedules names every kind once.
    for bad in [{"hit": 2.0}, {"hit": 2.0, "block": 2.0, "walk": 2.0}]:
        with pytest.raises(irlf.Error, match="every kind of failure once"):
            irlf.IRLF(horizon=6, max_iter=2, lam=bad).fit(model, d, {"hit": f, "block": g})
    with pytest.raises(irlf.Error, match="needs failures by kind"):
        irlf.IRLF(horizon=6, max_iter=2, lam={"hit": 2.0}).fit(model, d, f)
    with pytest.raises(irlf.Error, match="non-empty list or dict"):
        irlf.IRLF(horizon=6, max_iter=2).fit(model, d, [])


def test_callback_sees_every_iteration_and_can_stop(mdp):
    _, _, model = mdp
    d = expert(model, np.array([0.5, 0.0, -0.5, 1.0, 0.0]), np.full(40, 1 / 40), 4)
    seen = []
    fit = irlf.MaxEntIRL(horizon=4, max_iter=10, callback=lambda i: seen.append(i["iteration"])).fit(model, d)
    assert seen == list(range(10)) and fit.n_iter_ == 10
    fit = irlf.MaxEntIRL(horizon=4, max_iter=10, callback=lambda i: i["iteration"] < 3).fit(model, d)
    assert fit.n_iter_ == 4 and fit.stop_ == "interrupted"

    def boom(info):
        raise RuntimeError("from the callback")

    with pytest.raises(RuntimeError, match="from the callback"):
        irlf.MaxEntIRL(horizon=4, max_iter=10, callback=boom).fit(model, d)


def big_model():
    P, F = random_mdp(S=20000, A=4, K=8, seed=3, succ=4)
    return irlf.Model(P, F, n_actions=4)


@contextlib.contextmanager
def ctrl_c(after=0.5, every=0.5):
    """Presses Ctrl-C (``_thread.interrupt_main``) ``after`` seconds into the
    block and again every ``every`` seconds until it ends, as a user would
    press it again; a press that lands as the block ends is absorbed. One
    press is enough for the code under test; pressing again keeps the test
    from depending on a single press landing (one that is lost leaves the
    fit to run to its budget)."""
    done = threading.Event()

    def press():
        if done.wait(after):
            return
        while True:
            _thread.interrupt_main()
            if done.wait(every):
                return

    presser = threading.Thread(target=press, daemon=True)
    presser.start()
    try:
        yield
    finally:
        while True:
            try:
                done.set()
                presser.join()
                time.sleep(0.01)  # a press sent before `done` lands here
                break
            except KeyboardInterrupt:
                pass


def test_ctrl_c_interrupts_a_long_fit_between_iterations():
    model = big_model()
    # An expert's expectations (feasible, so the fit runs until stopped) and
    # a step small enough not to diverge.
    d = expert(model, np.linspace(-0.5, 0.5, 8), np.full(20000, 1 / 20000), 30)
    t0 = time.perf_counter()
    with ctrl_c(), pytest.raises(KeyboardInterrupt):
        irlf.MaxEntIRL(horizon=30, learning_rate=1e-3, max_iter=100_000).fit(model, d)
    assert time.perf_counter() - t0 < 30


def test_the_gil_is_released_while_rust_plans():
    model = big_model()
    w = np.linspace(-1, 1, 8)
    ticks = []
    done = threading.Event()

    def tick():
        while not done.is_set():
            ticks.append(1)
            time.sleep(0.001)

    th = threading.Thread(target=tick)
    th.start()
    t0 = time.perf_counter()
    for _ in range(5):
        model.plan(w, horizon=40)
    elapsed = time.perf_counter() - t0
    done.set()
    th.join()
    # A thread holding the GIL throughout would allow no ticks at all.
    assert len(ticks) > 0.2 * elapsed / 0.001 * 0.1, (len(ticks), elapsed)


def test_builtin_takes_a_domain_it_was_not_written_for(monkeypatch):
    # The registry's example domain, switched on by the environment: the
    # package has no line naming it, and builds it all the same.
    monkeypatch.setenv("IRLF_EXAMPLE_DOMAIN", "1")
    model, w_d, w_f = irlf.builtin("example")
    assert (model.n_states, model.n_actions, model.n_features) == (2, 2, 1)
    np.testing.assert_array_equal(w_d, [1.0])
    np.testing.assert_array_equal(w_f, [-1.0])
    monkeypatch.delenv("IRLF_EXAMPLE_DOMAIN")
    with pytest.raises(irlf.ConfigError, match="unknown domain `example`"):
        irlf.builtin("example")


def test_builtin_domains_and_bundles(tmp_path):
    model, w_d, w_f = irlf.builtin("grid", "contrasting")
    assert (model.n_states, model.n_actions, model.n_features) == (3125, 5, 20)
    model, w_d, w_f = irlf.builtin("factory")
    assert model.n_states == 512 and w_d.shape == (5,)
    with pytest.raises(irlf.ConfigError):
        irlf.builtin("grid", "nonsense")
    P, F = random_mdp(S=10, A=2, K=3)
    np.savez(tmp_path / "m.npz", n_states=10, n_actions=2, transition_indptr=P.indptr,
             transition_indices=P.indices, transition_data=P.data, features=F)
    m = irlf.Model.from_bundle(str(tmp_path / "m.npz"))
    np.testing.assert_array_equal(
        m.plan(np.ones(3), horizon=3).probs,
        irlf.Model(P, F, n_actions=2).plan(np.ones(3), horizon=3).probs)


def test_bundles_are_read_headers_first_with_the_commands_errors(tmp_path):
    P, F = random_mdp(S=10, A=2, K=3)
    arrays = dict(n_states=10, n_actions=2, transition_indptr=P.indptr,
                  transition_indices=P.indices, transition_data=P.data, features=F)
    np.savez_compressed(tmp_path / "ok.npz", **arrays)
    m = irlf.Model.from_bundle(tmp_path / "ok.npz")
    assert (m.n_states, m.n_actions, m.n_features) == (10, 2, 3)
    # A transition_data that declares 2^27 values beside 40 indices is
    # refused from the headers: the zeros are never decoded.
    big = dict(arrays, transition_data=np.zeros(1 << 27))
    np.savez_compressed(tmp_path / "bomb.npz", **big)
    assert (tmp_path / "bomb.npz").stat().st_size < 2 << 20
    with pytest.raises(irlf.ModelError, match="must be 1-D of the same length"):
        irlf.Model.from_bundle(tmp_path / "bomb.npz")
    # The decoded-size limit, from the argument or the variable.
    with pytest.raises(irlf.ModelError, match="decoded-size limit of 100 bytes"):
        irlf.Model.from_bundle(tmp_path / "ok.npz", max_decoded_bytes=100)
    with pytest.raises(irlf.ConfigError):
        irlf.Model.from_bundle(tmp_path / "ok.npz", max_decoded_bytes=0)
    # A truncated file and a missing array name the file.
    raw = (tmp_path / "ok.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(irlf.ModelError, match="cut.npz"):
        irlf.Model.from_bundle(tmp_path / "cut.npz")
    np.savez(tmp_path / "nodata.npz", **{k: v for k, v in arrays.items() if k != "transition_data"})
    with pytest.raises(irlf.ModelError, match="missing array `transition_data`"):
        irlf.Model.from_bundle(tmp_path / "nodata.npz")


@pytest.fixture(scope="module")
def nav():
    # The domain's generator, model and features on a 3 x 3 grid (1,296
    # states), with a short ground truth.
    return irlf.socialnav("quick", seed=7, grid=3, ground_truth_iterations=3)


def test_socialnav_plans_on_its_factored_model_as_numpy_on_the_product(nav):
    m = nav.model
    S, A = 3 ** 4 * 16, 9
    assert m.kind == "factored" and nav.horizon == 30 and nav.grid == 3 and nav.seed == 7
    assert (m.n_states, m.n_actions, m.n_features, m.support) == (S, A, 1401, "per-state-action")
    sd, ad = nav.runs("d")
    sf, af = nav.runs("f")
    assert sd.shape == ad.shape == (47, 30) and sf.shape == af.shape == (59, 30)
    assert sd.dtype == np.int64 and 0 <= sd.min() and sd.max() < S and ad.max() < A
    # The spec's 47 expert runs (24 past a walker, 23 past a stander) and
    # 59 failures of three kinds (20 run into the person, 20 follow a
    # walker, 19 block).
    assert nav.run_kinds("d") == ["expert"] * 47
    kinds = nav.run_kinds("f")
    assert {k: kinds.count(k) for k in set(kinds)} == {"run_into": 20, "follow": 20, "block": 19}
    P, F = m.transition_matrix(), m.feature_matrix()
    assert P.shape == (S * A, S) and P.nnz == m.nnz_equivalent > m.nnz
    np.testing.assert_allclose(np.asarray(P.sum(axis=1)).ravel(), 1.0, rtol=0, atol=1e-12)
    assert F.shape == (S * A, 1401) and set(np.unique(F.data)) == {1.0}
    w = np.random.default_rng(1).uniform(-0.5, 0.5, 1401)
    pol = m.plan(w, horizon=30)
    pi, values = soft_plan(P, F @ w, S, A, 30)
    np.testing.assert_allclose(pol.probs, pi, rtol=0, atol=1e-10)
    np.testing.assert_allclose(pol.values, values, rtol=1e-12, atol=1e-10)
    # The same matrices as a CSR model give the factored model's policy.
    csr = irlf.Model(P, F, n_actions=A)
    assert csr.kind == "csr" and csr.nnz == P.nnz
    np.testing.assert_allclose(csr.plan(w, horizon=30).probs, pol.probs, rtol=0, atol=1e-12)
    # D's expectations by eq. (5) from the runs, and the forward pass.
    demos = nav.demonstrations()
    np.testing.assert_allclose(
        demos.feature_expectations, np.asarray(F[(sd * A + ad).ravel()].sum(axis=0)).ravel() / 47,
        rtol=0, atol=1e-12)
    np.testing.assert_allclose(demos.start, np.bincount(sd[:, 0], minlength=S) / 47, atol=1e-15)
    occ = forward(P, pi, demos.start, S, A)
    np.testing.assert_allclose(m.feature_expectations(pol, demos.start),
                               F.T @ occ.reshape(-1), rtol=0, atol=1e-10)


def test_socialnav_ground_truth_is_mce_irl_on_d_and_on_f_and_is_cached(nav, tmp_path):
    w_d, w_f, info = nav.ground_truth(tmp_path, with_info=True)
    assert not info["cached"] and nav.ground_truth_iterations == 3
    assert nav.learning_rate is None and nav.ground_truth_l2 > 0
    # The same fit as a user's: L-BFGS with the settings' penalty, tolerance
    # and budgets, returning its best iterate. The ground truth plans on the
    # states the starts and the data can reach (the same policy there, bit
    # for bit), where the user's fit plans on the whole model; only the
    # forward pass's chunk sums, grouped by model size, round differently.
    learner = irlf.MaxEntIRL(horizon=nav.horizon, optimizer="lbfgs", max_iter=3,
                             tol=nav.ground_truth_tolerance, l2=nav.ground_truth_l2,
                             max_planner_calls=nav.ground_truth_planner_calls)
    fit_d = learner.fit(nav.model, nav.demonstrations())
    np.testing.assert_allclose(w_d, fit_d.weights_, rtol=1e-9, atol=1e-12)
    assert info["planner_calls_d"] == fit_d.planner_calls_ and info["stop_d"] == fit_d.stop_reason_
    np.testing.assert_allclose(w_f, learner.fit(nav.model, nav.failures()).weights_,
                               rtol=1e-9, atol=1e-12)
    assert info["mismatch_d"] > 0 and info["mismatch_f"] > 0
    again = nav.ground_truth(str(tmp_path), with_info=True)
    assert again[2]["cached"] and again[2]["key"] == info["key"]
    np.testing.assert_array_equal(again[0], w_d)
    np.testing.assert_array_equal(again[1], w_f)


def test_socialnav_ground_truth_stops_on_ctrl_c_and_caches_nothing(tmp_path):
    # The quick grid: a ground truth of tens of seconds, interrupted after 0.5.
    long = irlf.socialnav("quick", seed=7, ground_truth_iterations=10 ** 7,
                          ground_truth_tolerance=0.0)
    t0 = time.perf_counter()
    with ctrl_c(), pytest.raises(KeyboardInterrupt):
        long.ground_truth(tmp_path)
    assert time.perf_counter() - t0 < 30
    assert list(tmp_path.iterdir()) == []


def test_socialnav_rollouts_reach_the_target_as_often_as_the_exact_first_passage(nav):
    m = nav.model
    S, A, h = m.n_states, m.n_actions, nav.horizon
    w = np.random.default_rng(2).uniform(-0.3, 0.3, m.n_features)
    pol = m.plan(w, horizon=h)
    # P(the robot's cell is in the target region at some t in 0..=h) by
    # backward induction on the CSR product.
    P = m.transition_matrix()
    target = np.zeros(S, dtype=bool)
    target[np.asarray(nav.target_states)] = True
    q = target.astype(float)
    for t in reversed(range(h)):
        q = np.where(target, 1.0, (pol.probs[t] * (P @ q).reshape(S, A)).sum(axis=1))
    starts = nav.draw_starts(12, seed=5)
    assert starts.dtype == np.int64 and starts.shape == (12,) and starts.max() < S
    np.testing.assert_array_equal(starts, nav.draw_starts(12, seed=5))
    n = 4000
    b = nav.behaviour(pol, starts, per_start=n, seed=3)
    exact = q[starts]
    # Rates of n seeded rollouts within 5 binomial standard errors.
    assert np.all(np.abs(b["reach"] - exact) <= 5 * np.sqrt(exact * (1 - exact) / n) + 1e-12), (
        b["reach"], exact)
    assert np.all(b["reach_without_contact"] <= np.minimum(b["reach"], 1 - b["contact"]) + 1e-12)
    assert np.all((0 <= b["walker_path"]) & (b["walker_path"] <= 1))
    assert np.all(b["min_distance_m"] >= 0)
    assert b["summary"]["reach_rate"] == pytest.approx(b["reach"].mean(), abs=1e-15)
    again = nav.behaviour(pol, starts, per_start=n, seed=3)
    np.testing.assert_array_equal(again["reach"], b["reach"])
    with pytest.raises(irlf.ModelError, match="starts is empty"):
        nav.behaviour(pol, np.array([], dtype=np.int64))
    with pytest.raises(irlf.ModelError, match=rf"starts\[1\] = {S} is not a valid index"):
        nav.behaviour(pol, [0, S])
    with pytest.raises(irlf.ConfigError, match="per_start"):
        nav.behaviour(pol, starts, per_start=0)
    with pytest.raises(irlf.ModelError, match="the policy has"):
        nav.behaviour(irlf.builtin("factory")[0].plan(np.zeros(5), horizon=3), starts)


def test_socialnav_settings_and_options_are_checked():
    with pytest.raises(irlf.ConfigError, match="preset must be 'full' or 'quick'"):
        irlf.socialnav("medium")
    with pytest.raises(irlf.ConfigError, match="grid.n = 0"):
        irlf.socialnav("quick", grid=0)
    with pytest.raises(irlf.ConfigError, match="ground_truth_iterations = 0"):
        irlf.socialnav("quick", grid=3, ground_truth_iterations=0)
    with pytest.raises(irlf.ConfigError, match="one scenario"):
        irlf.builtin("socialnav", "crowd")
    with pytest.raises(irlf.ConfigError, match="'socialnav' only"):
        irlf.builtin("factory", preset="quick")


def test_no_input_reaches_a_panic():
    # A handful of hostile inputs: each is an irlf.Error (a ValueError),
    # never pyo3's PanicException.
    P, F = random_mdp(S=6, A=2, K=2)
    cases = [
        lambda: irlf.Model(P, F[:5], n_actions=2),
        lambda: irlf.Model(P, F, n_actions=3),
        lambda: irlf.Model(P, F, n_actions=0),
        lambda: irlf.Model(sp.csr_matrix((12, 6)), F, n_actions=2),
        lambda: irlf.Model(P, np.full((6, 2), np.inf), n_actions=2),
        lambda: irlf.Model(P.toarray() * 2, F, n_actions=2),
        lambda: irlf.Model(P, F, n_actions=2).plan(np.zeros(2), horizon=3, discount=1.5),
        lambda: irlf.Demonstrations.from_trajectories(irlf.Model(P, F, n_actions=2), [[0, 1]], [[0]]),
        lambda: irlf.Demonstrations.from_trajectories(irlf.Model(P, F, n_actions=2),
                                                      [[2 ** 62, 0]], [[0, 0]]),
        lambda: irlf.MaxEntIRL(horizon=3).fit(irlf.Model(P, F, n_actions=2),
                                              irlf.Demonstrations(np.zeros(3), np.full(6, 1 / 6))),
    ]
    for i, case in enumerate(cases):
        with pytest.raises(irlf.Error):
            case()


def test_the_example_of_docs_python_md_runs(tmp_path, monkeypatch):
    import pathlib
    import re

    doc = pathlib.Path(__file__).resolve().parents[3] / "docs" / "python.md"
    code = re.findall(r"```python\n(.*?)```", doc.read_text(), re.S)
    nav = [c for c in code if "irlf.socialnav(" in c]
    gym = [c for c in code if "import gymnasium" in c]
    rest = [c for c in code if c not in nav and c not in gym]
    assert len(nav) == 1 and len(rest) == 1 and len(gym) == 1
    monkeypatch.chdir(tmp_path)
    scope = {}
    exec(compile(rest[0], str(doc), "exec"), scope)
    assert scope["reward"].shape == (6, 6)
    assert scope["fit"].weights_failure_.shape == (12,)
    assert scope["fit"].stop_reason_ == "converged" and scope["fit"].failure_ is None
    # The social-navigation example as written, on a 3 x 3 grid with a
    # 3-iteration ground truth (the quick preset's takes 19 s; docs/python.md
    # gives the timings).
    small = irlf.socialnav
    monkeypatch.setattr(irlf, "socialnav", lambda preset, **kw: small(
        preset, grid=3, ground_truth_iterations=3, **kw))
    scope = {}
    exec(compile(nav[0], str(doc), "exec"), scope)
    assert scope["w_d"].shape == scope["fit"].weights_failure_.shape == (1401,)
    assert scope["fit"].n_iter_ == 15 and (tmp_path / "gt").is_dir()


def numpy_fit(P, F, S, A, h, mu_d, start, iters, alpha, mu_f=None, lam=None):
    """The paper's loop in NumPy: w^D <- w^D - alpha (mu_pi - mu~D) (eq. 36)
    and, with failures, w^F <- (mu_pi|F - mu~F) / lambda (eq. 38), lambda
    annealed as (initial, decay, min)."""
    K = F.shape[1]
    w, wf = np.zeros(K), np.zeros(K)
    lam_now = None if lam is None else lam[0]
    for it in range(iters):
        pi, _ = soft_plan(P, F @ (w + wf), S, A, h)
        mu = forward(P, pi, start, S, A).sum(axis=1) @ F
        if it + 1 == iters:
            break
        w = w - alpha * (mu - mu_d)
        if mu_f is not None:
            wf = (mu - mu_f) / lam_now
            if lam_now > lam[2]:
                lam_now = max(lam[1] * lam_now, lam[2])
    return w, wf


def test_short_fits_agree_with_numpy(mdp):
    P, F, model = mdp
    S, A, h = 40, 3, 6
    start = np.full(S, 1 / S)
    d = expert(model, np.array([1.0, -1.0, 0.5, 0.0, -0.5]), start, h)
    f = expert(model, np.array([-1.0, 1.0, 0.0, 0.5, 0.5]), start, h)
    # The reference returns the last iterate.
    mce = irlf.MaxEntIRL(horizon=h, learning_rate=0.08, max_iter=12, return_last=True).fit(model, d)
    w, _ = numpy_fit(P, F, S, A, h, d.feature_expectations, start, 12, 0.08)
    np.testing.assert_allclose(mce.weights_, w, rtol=0, atol=1e-9)
    fit = irlf.IRLF(horizon=h, learning_rate=0.08, max_iter=12, return_last=True,
                    lam=irlf.Annealed(5.0, 0.9, 1 / 0.7)).fit(model, d, f)
    w, wf = numpy_fit(P, F, S, A, h, d.feature_expectations, start, 12, 0.08,
                      mu_f=f.feature_expectations, lam=(5.0, 0.9, 1 / 0.7))
    np.testing.assert_allclose(fit.weights_, w, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fit.weights_failure_, wf, rtol=0, atol=1e-9)


def test_arrays_stay_valid_after_the_model_and_policy_are_dropped():
    import gc

    P, F = random_mdp(S=30, A=2, K=3, seed=5)
    model = irlf.Model(P, F, n_actions=2)
    pol = model.plan(np.ones(3), horizon=7)
    probs, values = pol.probs, pol.values
    want = probs.copy()
    fit = irlf.MaxEntIRL(horizon=7, max_iter=3).fit(
        model, irlf.Demonstrations(np.ones(3), np.full(30, 1 / 30)))
    weights, history = fit.weights_, fit.history_
    w_want, dual_want = weights.copy(), history["dual"].copy()
    del model, pol, fit
    gc.collect()
    # Each array holds its owner (the policy, or the buffer it was moved
    # into) as its base object.
    assert probs.base is not None and weights.base is not None
    np.testing.assert_array_equal(probs, want)
    assert np.isfinite(values).all()
    np.testing.assert_array_equal(weights, w_want)
    np.testing.assert_array_equal(history["dual"], dual_want)


def test_empty_demonstrations_and_bad_lambda_are_errors(mdp):
    _, _, model = mdp
    with pytest.raises(irlf.ModelError, match="empty"):
        irlf.Demonstrations.from_trajectories(model, np.zeros((0, 3), dtype=int),
                                              np.zeros((0, 3), dtype=int))
    d = irlf.Demonstrations(np.zeros(5), np.full(40, 1 / 40))
    for lam in [-1.0, 0.0, float("nan"), irlf.Annealed(5.0, 1.5, 1.0), irlf.Annealed(5.0, 0.9, -1.0)]:
        with pytest.raises(irlf.ConfigError, match="lambda"):
            irlf.IRLF(horizon=3, max_iter=2, lam=lam).fit(model, d, d)
    with pytest.raises(irlf.ConfigError, match="learning_rate"):
        irlf.MaxEntIRL(horizon=3, learning_rate=-0.1).fit(model, d)


def slippery_ring(features=None):
    """Five states on a ring and a slip state 5 that every action of every
    ring state reaches with probability 0.1 (one-hot state features unless
    given)."""
    P = np.zeros((6 * 2, 6))
    for s in range(5):
        P[s * 2 + 0, s] = 0.9
        P[s * 2 + 1, (s + 1) % 5] = 0.9
        P[s * 2 + 0, 5] = P[s * 2 + 1, 5] = 0.1
    P[10, 0] = P[11, 0] = 1.0
    return irlf.Model(sp.csr_matrix(P), np.eye(6) if features is None else features, n_actions=2)


def test_demonstrations_out_of_reach_warn_unbounded_and_l2_fixes_them():
    model = slippery_ring()
    # Trajectories that never slip: every step is possible, but no policy
    # avoids state 5.
    states = [[(s0 + t) % 5 for t in range(5)] for s0 in range(5)] + [[s0] * 5 for s0 in range(5)]
    actions = [[1] * 5] * 5 + [[0] * 5] * 5
    d = irlf.Demonstrations.from_trajectories(model, states, actions)
    for optimizer in ["lbfgs", "fixed"]:
        learner = irlf.MaxEntIRL(horizon=5, learning_rate=0.1, max_iter=2000, optimizer=optimizer)
        with pytest.warns(irlf.FitFailureWarning, match=r"feature 5 \(weight to minus infinity"):
            learner.fit(model, d)
        assert learner.stop_reason_ == "unbounded", learner.stop_
        assert learner.stop_.startswith("unbounded dual") and "l2" in learner.failure_
        assert learner.n_iter_ < 2000
    # With an L2 penalty the fit converges where mu_pi - mu~ = -l2 w.
    pen = irlf.MaxEntIRL(horizon=5, max_iter=500, optimizer="lbfgs", tol=1e-10, l2=0.1).fit(model, d)
    assert pen.stop_reason_ == "converged" and pen.failure_ is None
    start = d.start
    mu = model.feature_expectations(model.plan(pen.weights_, horizon=5), start)
    np.testing.assert_allclose(mu - d.feature_expectations, -0.1 * pen.weights_, atol=1e-8)


def test_a_step_of_probability_zero_is_refused_naming_it():
    model = slippery_ring()
    with pytest.raises(irlf.ModelError, match="trajectory 1, step 1: state 2 under action 1 cannot reach "
                                              "the next state 4"):
        irlf.Demonstrations.from_trajectories(model, [[0, 1, 2, 3, 4], [1, 2, 4, 0, 1]], [[1] * 5] * 2)
    d = irlf.Demonstrations.from_trajectories(model, [[0, 1, 2, 3, 4], [1, 2, 4, 0, 1]], [[1] * 5] * 2,
                                              check=False)
    assert d.feature_expectations.shape == (6,)


def test_adam_step_is_relative_for_irlf_and_absolute_for_mce_irl_unless_told(mdp):
    _, _, model = mdp
    start = np.full(40, 1 / 40)
    d = expert(model, np.array([1.0, -1.0, 0.5, 0.0, -0.5]), start, 8)
    f = expert(model, np.array([-1.0, 1.0, 0.0, 0.5, 0.5]), start, 8)
    ab = irlf.MaxEntIRL(horizon=8, max_iter=2, optimizer="adam").fit(model, d)
    rel = irlf.MaxEntIRL(horizon=8, max_iter=2, optimizer="adam", adam_relative=True).fit(model, d)
    g0 = rel.history_["gradient_max"][0]
    # Adam's first step moves every weight by the step (times g0 if relative).
    np.testing.assert_allclose(np.abs(ab.history_["weights"][1]), 0.1, rtol=1e-6)
    np.testing.assert_allclose(np.abs(rel.history_["weights"][1]), 0.1 * g0, rtol=1e-6)
    both = [irlf.IRLF(horizon=8, max_iter=2, optimizer="adam", lam=2.0, adam_relative=r).fit(model, d, f)
            for r in (None, False)]
    np.testing.assert_allclose(np.abs(both[0].history_["weights"][1]), 0.1 * g0, rtol=1e-6)
    np.testing.assert_allclose(np.abs(both[1].history_["weights"][1]), 0.1, rtol=1e-6)


def test_the_learners_defaults_are_the_rust_constants():
    import inspect
    assert irlf._irlf.DEFAULT_LEARNING_RATE == 0.08
    assert irlf._irlf.DEFAULT_LAMBDA == 1 / 0.9
    learner = inspect.signature(irlf.MaxEntIRL.__init__).parameters
    assert learner["learning_rate"].default == irlf._irlf.DEFAULT_LEARNING_RATE
    assert inspect.signature(irlf.IRLF.__init__).parameters["lam"].default == 1 / 0.9


def test_a_fit_beyond_its_memory_budget_is_a_memory_error_before_it_allocates(monkeypatch):
    # The slippery ring's one-hot state features among 2^16 features.
    k = 1 << 16
    model = slippery_ring(sp.csr_matrix((np.ones(6), (np.arange(6), np.arange(6))), shape=(6, k)))
    d = irlf.Demonstrations.from_trajectories(model, [[0, 1, 2, 3, 4]], [[1] * 5])
    # 100 iterations hold 106 vectors of 2^16 values: 55,574,528 bytes.
    with pytest.raises(MemoryError, match=r"106 vectors of 65536 values \(55574528 bytes\), more than "
                                          r"the 1000000 bytes of max_memory; raise it with max_memory or IRLF_MAX_MEMORY"):
        irlf.MaxEntIRL(horizon=5, max_iter=100, max_memory=1_000_000).fit(model, d)
    # IRLF holds two per iterate: 8 + 2 * 101.
    with pytest.raises(MemoryError, match=r"210 vectors"):
        irlf.IRLF(horizon=5, max_iter=100, max_memory=1_000_000).fit(model, d, d)
    # Within the budget the fit runs.
    fit = irlf.MaxEntIRL(horizon=5, max_iter=3, max_memory=100_000_000).fit(model, d)
    assert fit.n_iter_ == 3
    # The environment variable sets the budget when the learner does not.
    monkeypatch.setenv("IRLF_MAX_MEMORY", "1000")
    with pytest.raises(MemoryError, match="1000 bytes of IRLF_MAX_MEMORY"):
        irlf.MaxEntIRL(horizon=5, max_iter=3).fit(model, d)
    monkeypatch.setenv("IRLF_MAX_MEMORY", "lots")
    with pytest.raises(irlf.ConfigError, match='IRLF_MAX_MEMORY="lots" is not a positive number of bytes'):
        irlf.MaxEntIRL(horizon=5, max_iter=3).fit(model, d)
    with pytest.raises(irlf.ConfigError, match='max_memory="0" is not a positive number of bytes'):
        irlf.MaxEntIRL(horizon=5, max_iter=3, max_memory=0).fit(model, d)
