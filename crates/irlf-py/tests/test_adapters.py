"""Models from environments, episodes, sampling, evaluation and policies
from probabilities: each checked against a hand computation or a second
code path. The gymnasium tests run where gymnasium is installed (the
package's ``gymnasium`` extra; CI installs it) and are skipped otherwise."""

import numpy as np
import pytest
import scipy.sparse as sp

import irlf


def chain(n=5, slip=0.2):
    """A corridor 0 .. n-1: action 0 goes right with probability 1 - slip
    (else stays), action 1 stays; the last state is absorbing (both
    actions stay). Per-state one-hot features."""
    A = 2
    P = np.zeros((n * A, n))
    for s in range(n):
        if s == n - 1:
            P[s * A + 0, s] = P[s * A + 1, s] = 1.0
            continue
        P[s * A + 0, s + 1] = 1.0 - slip
        P[s * A + 0, s] = slip
        P[s * A + 1, s] = 1.0
    return irlf.Model(sp.csr_matrix(P), np.eye(n), n_actions=A), P


# ---- float32 input, models from seals-like objects ------------------------


class SealsLike:
    """The attributes of a seals TabularModelPOMDP, in float32 as seals
    ships them."""

    def __init__(self, S=7, A=3, O=4, seed=0, reward_shape="state"):
        rng = np.random.default_rng(seed)
        T = rng.random((S, A, S)).astype(np.float32)
        T /= T.sum(axis=2, keepdims=True)  # normalised in float32 arithmetic
        self.transition_matrix = T
        self.observation_matrix = rng.random((S, O)).astype(np.float32)
        self.state_weights = rng.normal(size=O)
        if reward_shape == "state":
            self.reward_matrix = self.observation_matrix.astype(np.float64) @ self.state_weights
        else:
            self.reward_matrix = rng.normal(size=(S, A))
        self.horizon = 9
        d = rng.random(S)
        self.initial_state_dist = d / d.sum()


def test_float32_rows_are_renormalised_in_float64():
    env = SealsLike()
    T = env.transition_matrix
    sums = T.astype(np.float64).sum(axis=2)
    assert np.abs(sums - 1).max() > 1e-9  # the Rust check alone would refuse it
    model = irlf.Model(T, env.observation_matrix)
    P = model.transition_matrix().toarray().reshape(T.shape)
    want = T.astype(np.float64) / sums[:, :, None]
    assert np.abs(P - want).max() <= 1e-16
    assert np.abs(P.sum(axis=2) - 1).max() <= 1e-15
    # A sparse float32 matrix takes the same path.
    m2 = irlf.Model(sp.csr_matrix(T.reshape(-1, T.shape[2])), env.observation_matrix,
                    n_actions=T.shape[1])
    assert np.abs(m2.transition_matrix().toarray() - P.reshape(-1, T.shape[2])).max() <= 1e-16


def test_a_float32_row_off_by_more_than_rounding_is_refused_by_name():
    T = SealsLike().transition_matrix.copy()
    T[2, 1] *= np.float32(0.999)
    with pytest.raises(irlf.ModelError, match=r"state 2, action 1\).*float32 rounding"):
        irlf.Model(T, np.eye(T.shape[0]))
    # float64 rows off by the same amount keep the 1e-9 rule and its hint.
    with pytest.raises(irlf.ModelError, match="normalise each row|distribution P"):
        irlf.Model(T.astype(np.float64), np.eye(T.shape[0]))


def test_from_seals_builds_the_model_reward_start_and_weights():
    env = SealsLike()
    em = irlf.Model.from_seals(env)
    S, A, _ = env.transition_matrix.shape
    assert em.model.n_states == S and em.model.n_actions == A
    assert em.horizon == 9 and not em.absorbing.any()
    np.testing.assert_array_equal(em.start, env.initial_state_dist)
    np.testing.assert_allclose(em.reward, np.repeat(env.reward_matrix[:, None], A, axis=1))
    # Observation features span the reward: weights found and exact.
    assert em.weights is not None
    np.testing.assert_allclose(em.model.reward(em.weights), env.reward_matrix, atol=1e-12)
    # The value of a policy under the reward, by hand in NumPy.
    pol = em.model.plan(em.weights, horizon=env.horizon)
    T = em.model.transition_matrix().toarray().reshape(S, A, S)
    d, value = em.start.copy(), 0.0
    for t in range(env.horizon):
        value += np.einsum("s,sa,sa->", d, pol.probs[t], em.reward)
        d = np.einsum("s,sa,sat->t", d, pol.probs[t], T)
    assert abs(em.model.evaluate(pol, em.reward, em.start) - value) < 1e-12
    assert abs(em.model.evaluate(pol, em.weights, em.start) - value) < 1e-12
    # A reward per state-action: no per-state weights reproduce it.
    em2 = irlf.Model.from_seals(SealsLike(reward_shape="state-action"))
    assert em2.weights is None
    em3 = irlf.Model.from_seals(SealsLike(reward_shape="state-action"), features="state-action")
    np.testing.assert_array_equal(em3.weights, em3.reward.reshape(-1))


def test_from_seals_names_what_an_object_lacks():
    class Half:
        transition_matrix = np.ones((2, 1, 2)) / 2

    with pytest.raises(irlf.Error, match="reward_matrix, initial_state_dist"):
        irlf.Model.from_seals(Half())


# ---- episodes ---------------------------------------------------------------


def test_from_episodes_pads_ended_episodes_and_matches_a_hand_count():
    model, _ = chain()
    episodes = [
        ([0, 1, 2, 3, 4], [0, 0, 0, 0]),              # reaches the end: padded
        {"observations": [0, 0], "actions": [0, 1]},  # the states acted in only
        ([0, 1, 1, 2, 3, 4, 4], [0, 1, 0, 0, 0, 1]),
    ]
    # Episode 1 cannot be padded (no final state; it is not at the end):
    with pytest.raises(irlf.Error, match="episode 1 .*no final observation"):
        irlf.Demonstrations.from_episodes(model, episodes)
    episodes[1] = {"observations": [0, 0, 1], "actions": [0, 0]}
    with pytest.raises(irlf.ModelError, match="episode 1 .*state 1, which is not absorbing"):
        irlf.Demonstrations.from_episodes(model, episodes)
    episodes[1] = {"obs": [0, 1, 2, 3, 4, 4], "acts": [0, 0, 0, 0, 1]}
    demos = irlf.Demonstrations.from_episodes(model, episodes)
    # By hand: h = 6 (the longest); padded with state 4 and action 0.
    visits = np.zeros(5)
    for path in ([0, 1, 2, 3, 4, 4], [0, 1, 2, 3, 4, 4], [0, 1, 1, 2, 3, 4]):
        for s in path:
            visits[s] += 1
    np.testing.assert_allclose(demos.feature_expectations, visits / 3, atol=1e-15)
    np.testing.assert_array_equal(demos.start, [1, 0, 0, 0, 0])
    # A longer horizon pads further; pad="error" refuses short episodes.
    d8 = irlf.Demonstrations.from_episodes(model, episodes, horizon=8)
    assert abs(d8.feature_expectations[4] - (visits[4] + 6) / 3) < 1e-15
    with pytest.raises(irlf.Error, match="episode 0 has 4 actions, fewer than the horizon 6"):
        irlf.Demonstrations.from_episodes(model, episodes, pad="error")


class Trajectory:
    """The fields of imitation's ``Trajectory``: ``obs`` has one more entry
    than ``acts``."""

    def __init__(self, obs, acts, terminal=True):
        self.obs, self.acts, self.terminal = np.asarray(obs), np.asarray(acts), terminal


def test_from_episodes_takes_imitation_trajectories_and_checks_their_last_step():
    model, _ = chain()
    demos = irlf.Demonstrations.from_episodes(
        model, [Trajectory([0, 1, 2, 3, 4], [0, 0, 0, 0])], horizon=4)
    np.testing.assert_allclose(demos.feature_expectations, [1, 1, 1, 1, 0])
    # 0 -> 2 in one step is impossible: the final observation is checked.
    with pytest.raises(irlf.ModelError, match="episode 0: its last step .*reaches state 2"):
        irlf.Demonstrations.from_episodes(model, [Trajectory([0, 2], [0])])


@pytest.mark.parametrize("episode, message", [
    (([0, 1], []), "episode 0 has no actions"),
    (([0, 1, 2, 3], [0]), "episode 0: 4 observations for 1 actions"),
    (([[1, 0], [0, 1]], [0, 0]), "episode 0: observations have shape"),
    (([0.5, 1.0], [0, 0]), "episode 0: observations must be integers"),
    (([0, 9], [0]), "episode 0: observation 1 is 9, not one of the model's 5 states"),
    (([0, 1], [2]), "episode 0: action 0 is 2, not one of the model's 2 actions"),
    ("nonsense", "episode 0: expected an .observations, actions. pair"),
])
def test_every_malformed_episode_is_named(episode, message):
    model, _ = chain()
    with pytest.raises(irlf.Error, match=message):
        irlf.Demonstrations.from_episodes(model, [episode])


def test_from_episodes_refuses_long_episodes_and_bad_settings():
    model, _ = chain()
    ep = ([0, 1, 2, 3], [0, 0, 0])
    with pytest.raises(irlf.Error, match="episode 1 has 3 actions, more than the horizon 2"):
        irlf.Demonstrations.from_episodes(model, [([0, 1, 2], [0, 0]), ep], horizon=2)
    with pytest.raises(irlf.ConfigError, match="horizon must be a non-negative integer, got -1"):
        irlf.Demonstrations.from_episodes(model, [ep], horizon=-1)
    with pytest.raises(irlf.ConfigError, match="pad must be"):
        irlf.Demonstrations.from_episodes(model, [ep], pad="zero")
    with pytest.raises(irlf.Error, match="the list is empty"):
        irlf.Demonstrations.from_episodes(model, [])


def test_ragged_trajectories_and_negative_horizons_are_irlf_errors():
    model, _ = chain()
    with pytest.raises(irlf.Error, match="different lengths .*from_episodes"):
        irlf.Demonstrations.from_trajectories(model, [[0, 1], [0]], [[0, 0], [0]])
    with pytest.raises(irlf.ConfigError, match="horizon must be a non-negative integer, got -1"):
        model.plan(np.zeros(5), horizon=-1)
    demos = irlf.Demonstrations.from_trajectories(model, [[0, 1]], [[0, 0]])
    with pytest.raises(irlf.ConfigError, match="horizon"):
        irlf.MaxEntIRL(horizon=-1).fit(model, demos)


# ---- policies in and out ----------------------------------------------------


def test_state_marginals_by_hand_and_summing_to_the_visitation():
    model, P = chain(slip=0.2)
    # Always move right: P(at the end by step t) is a negative binomial.
    probs = np.zeros((6, 5, 2))
    probs[:, :, 0] = 1.0
    pol = irlf.Policy.from_probs(model, probs)
    m = model.state_marginals(pol, np.eye(5)[0])
    assert m.shape == (7, 5)
    np.testing.assert_allclose(m.sum(axis=1), 1.0, atol=1e-15)
    d = np.eye(5)[0]
    for t in range(7):
        np.testing.assert_allclose(m[t], d, atol=1e-15)
        d = d @ P[0::2]  # action 0's rows
    vis = model.visitation(pol, np.eye(5)[0]).reshape(5, 2).sum(axis=1)
    np.testing.assert_allclose(m[:6].sum(axis=0), vis, atol=1e-14)
    # Two starts at once.
    both = model.state_marginals(pol, np.eye(5)[[0, 3]])
    assert both.shape == (2, 7, 5)
    np.testing.assert_array_equal(both[0], m)


def test_sampled_episodes_follow_the_model_and_the_marginals():
    model, P = chain(slip=0.3)
    pol = model.plan(np.array([0.0, 0.0, 0.0, 0.0, 1.0]), horizon=5)
    start = np.array([0.5, 0.5, 0, 0, 0])
    states, actions = pol.sample(model, start, 20_000, seed=11)
    assert states.shape == (20_000, 6) and actions.shape == (20_000, 5)
    assert states.dtype == np.int64 and actions.dtype == np.int64
    # Every step possible; the empirical marginals within 5 standard errors.
    for t in range(5):
        p = P[states[:, t] * 2 + actions[:, t], states[:, t + 1]]
        assert (p > 0).all()
    m = model.state_marginals(pol, start)
    for t in range(6):
        emp = np.bincount(states[:, t], minlength=5) / 20_000
        se = np.sqrt(m[t] * (1 - m[t]) / 20_000)
        assert (np.abs(emp - m[t]) <= 5 * se + 1e-12).all(), (t, emp, m[t])
    # Seeded: the same seed the same episodes, episode i independent of n.
    again, _ = pol.sample(model, start, 100, seed=11)
    np.testing.assert_array_equal(again, states[:100])
    other, _ = pol.sample(model, start, 100, seed=12)
    assert not np.array_equal(other, states[:100])
    s3, _ = pol.sample(model, 3, 10)
    assert (s3[:, 0] == 3).all()
    with pytest.raises(irlf.ConfigError, match="n must be a non-negative integer"):
        pol.sample(model, start, -1)
    with pytest.raises(irlf.ModelError, match="start state 7"):
        pol.sample(model, 7, 3)


def test_policy_from_probs_round_trips_and_is_validated():
    model, _ = chain()
    pol = model.plan(np.array([0.0, 0.1, 0.0, 0.0, 1.0]), horizon=4)
    start = np.eye(5)[0]
    copy = irlf.Policy.from_probs(model, np.array(pol.probs))
    np.testing.assert_array_equal(copy.probs, pol.probs)
    np.testing.assert_array_equal(model.feature_expectations(copy, start),
                                  model.feature_expectations(pol, start))
    assert pol.has_values and not copy.has_values
    with pytest.raises(irlf.Error, match="no soft values"):
        copy.values
    # float32 probabilities: renormalised in float64.
    f32 = irlf.Policy.from_probs(model, pol.probs.astype(np.float32))
    np.testing.assert_allclose(f32.probs.sum(axis=2), 1.0, atol=1e-15)
    # Stationary, with its horizon.
    st = irlf.Policy.from_probs(model, pol.probs[0], horizon=3)
    assert st.stationary and st.horizon == 3
    with pytest.raises(irlf.Error, match="needs horizon="):
        irlf.Policy.from_probs(model, pol.probs[0])
    bad = np.array(pol.probs)
    bad[2, 3] = [0.7, 0.7]
    with pytest.raises(irlf.ModelError, match="step 2 .*state 3"):
        irlf.Policy.from_probs(model, bad)
    with pytest.raises(irlf.ModelError, match=r"expected \(h, 5, 2\)"):
        irlf.Policy.from_probs(model, np.ones((4, 5, 3)) / 3)


def test_evaluate_agrees_between_weights_and_reward_tables():
    model, _ = chain()
    w = np.array([0.0, -0.5, 0.2, 0.0, 1.0])
    pol = model.plan(w, horizon=6)
    start = np.eye(5)[1]
    by_weights = model.evaluate(pol, w, start)
    by_table = model.evaluate(pol, model.reward(w)[:, None], start)
    assert abs(by_weights - by_table) < 1e-13
    assert abs(by_weights - model.feature_expectations(pol, start) @ w) < 1e-15
    two = model.evaluate(pol, w, np.eye(5)[[1, 2]])
    assert two.shape == (2,) and abs(two[0] - by_weights) < 1e-15
    with pytest.raises(irlf.Error, match="weights_or_reward has shape"):
        model.evaluate(pol, np.zeros((5, 3)), start)


def test_fits_give_their_planning_weights_and_reward():
    model, _ = chain()
    start = np.eye(5)[0]
    mu_d = model.feature_expectations(model.plan(np.array([0, 0, 0, 0, 1.0]), 6), start)
    mu_f = model.feature_expectations(model.plan(np.array([1.0, 0, 0, 0, 0]), 6), start)
    D, F = irlf.Demonstrations(mu_d, start), irlf.Demonstrations(mu_f, start)
    fit = irlf.IRLF(horizon=6, max_iter=5).fit(model, D, F)
    np.testing.assert_array_equal(fit.planning_weights_, fit.weights_ + fit.weights_failure_)
    np.testing.assert_allclose(fit.reward_, np.eye(5) @ fit.planning_weights_, atol=1e-15)
    m = irlf.MaxEntIRL(horizon=6, max_iter=5).fit(model, D)
    np.testing.assert_array_equal(m.planning_weights_, m.weights_)
    with pytest.raises(AttributeError):
        irlf.MaxEntIRL().reward_


# ---- gymnasium ----------------------------------------------------------------


def frozen_lake_by_hand(desc, slippery=True):
    """FrozenLake's dynamics from its map, written from gymnasium's rules
    (actions 0 left, 1 down, 2 right, 3 up; a slippery move goes in the
    intended direction or either perpendicular one, 1/3 each; reward 1 on
    entering G; H and G end the episode, so they are absorbing here)."""
    n_rows, n_cols = len(desc), len(desc[0])
    S, A = n_rows * n_cols, 4
    P = np.zeros((S * A, S))
    R = np.zeros((S, A))
    moves = {0: (0, -1), 1: (1, 0), 2: (0, 1), 3: (-1, 0)}
    for s in range(S):
        r, c = divmod(s, n_cols)
        for a in range(A):
            if desc[r][c] in "HG":
                P[s * A + a, s] = 1.0
                continue
            for b in ([(a - 1) % 4, a, (a + 1) % 4] if slippery else [a]):
                dr, dc = moves[b]
                nr, nc = min(max(r + dr, 0), n_rows - 1), min(max(c + dc, 0), n_cols - 1)
                t = nr * n_cols + nc
                p = 1.0 / 3.0 if slippery else 1.0
                P[s * A + a, t] += p
                R[s, a] += p * float(desc[nr][nc] == "G")
    start = np.array([float(ch == "S") for row in desc for ch in row])
    return P, R, start / start.sum()


def test_from_gymnasium_frozen_lake_equals_the_hand_built_model():
    gym = pytest.importorskip("gymnasium")
    desc = ["SFFF", "FHFH", "FFFH", "HFFG"]
    env = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=True)
    em = irlf.Model.from_gymnasium(env)
    P, R, start = frozen_lake_by_hand(desc)
    assert np.abs(em.model.transition_matrix().toarray() - P).max() <= 1e-15
    assert np.abs(em.reward - R).max() <= 1e-15
    np.testing.assert_array_equal(em.start, start)
    assert em.horizon == 100
    holes_and_goal = [i for i, ch in enumerate("".join(desc)) if ch in "HG"]
    assert list(np.flatnonzero(em.absorbing)) == holes_and_goal
    # Per-state features cannot hold a reward earned on entering G (it
    # depends on the action); per state-action ones can.
    assert em.weights is None
    sa = irlf.Model.from_gymnasium(env, features="state-action")
    # gymnasium gives a slip (1 - 1/3) / 2, one ulp from 1/3.
    assert np.abs(sa.weights - R.reshape(-1)).max() <= 1e-15
    assert sa.model.support == "per-state-action"


@pytest.mark.parametrize("names", [("CliffWalking-v1", "CliffWalking-v0"),
                                   ("Taxi-v4", "Taxi-v3"), ("FrozenLake8x8-v1",)])
def test_from_gymnasium_takes_the_toy_text_environments(names):
    gym = pytest.importorskip("gymnasium")
    # The newest version this gymnasium registers (the versions differ
    # between gymnasium releases; the transition tables do not).
    available = [n for n in names if n in gym.envs.registry]
    assert available, f"gymnasium registers none of {names}"
    env = gym.make(available[0])
    em = irlf.Model.from_gymnasium(env)
    S, A = env.observation_space.n, env.action_space.n
    assert (em.model.n_states, em.model.n_actions) == (S, A)
    assert abs(em.start.sum() - 1) < 1e-12
    # The expected reward is what the table says, averaged over outcomes.
    table = env.unwrapped.P
    for s in range(0, S, max(1, S // 23)):
        if em.absorbing[s]:
            assert (em.reward[s] == 0).all()
            continue
        for a in range(A):
            assert abs(em.reward[s, a] - sum(p * r for p, _, r, _ in table[s][a])) < 1e-12


def test_from_gymnasium_refuses_an_environment_without_a_table():
    class NotTabular:
        unwrapped = None

    with pytest.raises(irlf.Error, match="env.unwrapped.P"):
        irlf.Model.from_gymnasium(NotTabular())


def test_the_frozen_lake_example_of_docs_python_md_runs(capsys):
    pytest.importorskip("gymnasium")
    import pathlib
    import re

    doc = pathlib.Path(__file__).resolve().parents[3] / "docs" / "python.md"
    (code,) = [c for c in re.findall(r"```python\n(.*?)```", doc.read_text(), re.S)
               if "import gymnasium" in c]
    scope = {}
    exec(compile(code, str(doc), "exec"), scope)
    success, lake, h = scope["success"], scope["lake"], scope["h"]
    # Both fits stop for a normal reason, and both learned policies reach
    # the goal far more often than a uniformly random walk does.
    for fit in (scope["mce"], scope["irl_f"]):
        assert fit.failure_ is None, fit.stop_
    uniform = irlf.Policy.from_probs(lake.model, np.full((h, 16, 4), 0.25))
    walk = lake.model.state_marginals(uniform, lake.start)[-1, scope["goal"]]
    assert success["expert"] > 0.5
    assert success["MCE IRL"] > 2 * walk and success["IRLF"] > 2 * walk, (success, walk)
    # The numbers the document states are the ones the example prints.
    printed = capsys.readouterr().out
    (stated,) = re.findall(r"# prints (\{.*\})", code)
    assert printed.splitlines()[0] == stated, (printed, stated)
    assert "learned reward" in printed


def test_irlf_matches_imitation_s_functions():
    """irlf's plan and state marginals against imitation's MCE IRL
    functions on a seals-like model (float64, so that both see the same
    numbers): the policies to 1e-13, imitation's per-step occupancy ``Dt``
    (h + 1 rows) equal to ``state_marginals``, and its total ``D`` the
    visitation summed over actions plus the final state's row."""
    mce_irl = pytest.importorskip("imitation.algorithms.mce_irl")
    env = SealsLike(S=12, A=3, O=5, seed=4)
    env.transition_matrix = env.transition_matrix.astype(np.float64)
    env.transition_matrix /= env.transition_matrix.sum(axis=2, keepdims=True)
    env.state_dim, env.action_dim = 12, 3
    env.obs_dim = 5
    em = irlf.Model.from_seals(env, features="state")
    _, _, pi = mce_irl.mce_partition_fh(env, reward=env.reward_matrix)
    ours = em.model.plan(env.reward_matrix, horizon=env.horizon)
    assert np.abs(ours.probs - pi).max() < 1e-13
    out = mce_irl.mce_occupancy_measures(env, pi=pi)
    Dt, D = (out[0], out[1]) if out[0].ndim == 2 else (out[1], out[0])
    m = em.model.state_marginals(ours, em.start)
    assert np.abs(m - Dt).max() < 1e-13
    vis = em.model.visitation(ours, em.start).reshape(12, 3).sum(axis=1)
    assert np.abs(vis + m[-1] - D).max() < 1e-12


def test_on_frozen_lake_two_paths_agree_and_sampled_episodes_round_trip():
    """On gymnasium's FrozenLake: the expected return under the lake's
    reward (1 on entering G, absorbing after) is the probability of ending
    at G, computed once by ``evaluate`` from the visitation and once by
    ``state_marginals``; episodes drawn with ``policy.sample`` and read back
    by ``from_episodes`` give feature expectations within sampling error of
    the exact ones."""
    gym = pytest.importorskip("gymnasium")
    env = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=True)
    em = irlf.Model.from_gymnasium(env, features="state-action")
    goal = "".join(env.unwrapped.desc.astype(str).ravel()).index("G")
    h = 25
    pol = em.model.plan(50 * em.weights, horizon=h)
    reach = em.model.state_marginals(pol, em.start)[-1, goal]
    assert abs(em.model.evaluate(pol, em.reward, em.start) - reach) < 1e-12
    assert abs(em.model.evaluate(pol, em.weights, em.start) - reach) < 1e-12
    n = 4000
    states, actions = pol.sample(em.model, em.start, n, seed=5)
    # Every episode ends where the model says it may, and episodes that
    # reach G stay there.
    at_goal = states[:, -1] == goal
    assert abs(at_goal.mean() - reach) < 5 * np.sqrt(reach * (1 - reach) / n)
    # Cut each episode where gymnasium would end it (on entering H or G)
    # and let from_episodes pad it back.
    episodes = []
    for s, a in zip(states, actions):
        end = next((t + 1 for t in range(h) if em.absorbing[s[t + 1]]), h)
        episodes.append((s[:end + 1], a[:end]))
    assert min(len(a) for _, a in episodes) < h
    demos = irlf.Demonstrations.from_episodes(em.model, episodes, horizon=h)
    lake = irlf.Model.from_gymnasium(env)  # per-state features, same dynamics
    per_state = irlf.Demonstrations.from_episodes(lake.model, episodes, horizon=h)
    exact = lake.model.feature_expectations(
        irlf.Policy.from_probs(lake.model, np.array(pol.probs)), em.start)
    # Visits per state: each within 5 standard errors of the exact count
    # (the per-episode count is at most h, so its s.d. is at most h / 2).
    assert np.abs(per_state.feature_expectations - exact).max() < 5 * (h / 2) / np.sqrt(n)
    # Padding repeats action 0 in absorbing states; elsewhere the per
    # state-action counts add up to the per-state ones.
    sa = demos.feature_expectations.reshape(16, 4).sum(axis=1)
    np.testing.assert_allclose(sa, per_state.feature_expectations, atol=1e-12)


def test_sampled_seals_episodes_give_back_their_feature_expectations():
    env = SealsLike(S=9, A=3, O=4, seed=2)
    em = irlf.Model.from_seals(env)
    pol = em.model.plan(em.weights, horizon=env.horizon)
    states, actions = pol.sample(em.model, em.start, 20_000, seed=1)
    demos = irlf.Demonstrations.from_episodes(em.model, list(zip(states, actions)))
    exact = em.model.feature_expectations(pol, em.start)
    # Each feature is in [0, 1] per step: the per-episode sum has s.d. at
    # most h / 2.
    assert np.abs(demos.feature_expectations - exact).max() < 5 * (env.horizon / 2) / np.sqrt(20_000)
    np.testing.assert_allclose(demos.start, em.start, atol=0.02)
