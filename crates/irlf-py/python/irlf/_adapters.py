"""Models and demonstrations from the field's own environments and episodes:
gymnasium's tabular environments (``env.unwrapped.P``), seals-style tabular
models (``transition_matrix``, ``observation_matrix``, ``reward_matrix``,
``horizon``, ``initial_state_dist``), and episodes as ``(observations,
actions)`` pairs, dicts or imitation ``Trajectory`` objects.

The public entry points are :meth:`irlf.Model.from_gymnasium`,
:meth:`irlf.Model.from_seals` and :meth:`irlf.Demonstrations.from_episodes`;
this module holds their logic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, List, Optional, Tuple

import numpy as np

from ._irlf import ConfigError, Error, ModelError

# A dense least-squares fit of the reward to the features (for
# ``EnvModel.weights``) is tried only below this many feature entries.
_LSTSQ_MAX_ENTRIES = 20_000_000


@dataclass(frozen=True)
class EnvModel:
    """A model built from an environment, with what the environment says
    beside its dynamics.

    - ``model``: the :class:`irlf.Model`.
    - ``reward``: ``(S, A)``, the expected reward ``E[r | s, a]`` of taking
      ``a`` in ``s`` (0 in absorbing states).
    - ``start``: ``(S,)``, the initial-state distribution.
    - ``horizon``: the environment's episode length (gymnasium's
      ``spec.max_episode_steps``, seals' ``horizon``), or ``None``.
    - ``absorbing``: ``(S,)`` bool, the states made absorbing (every action
      stays, reward 0) because an episode ends on entering them.
    - ``weights``: weights ``w`` with ``features @ w == reward`` (per state
      or per state-action, as the features are), when some exist: always
      for ``features="state-action"``, for per-state features when the
      reward does not depend on the action and the features span it
      (checked to 1e-12 of the reward's scale); otherwise ``None``.
    """

    model: Any
    reward: np.ndarray
    start: np.ndarray
    horizon: Optional[int]
    absorbing: np.ndarray
    weights: Optional[np.ndarray]


def _discrete_size(space: Any, name: str) -> int:
    n = getattr(space, "n", None)
    if n is None or not isinstance(int(n), int) or int(n) < 1:
        raise Error(
            f"from_gymnasium: the environment's {name} space is {space!r}; a tabular model "
            "needs Discrete spaces"
        )
    return int(n)


def _features_for(choice: Any, n_states: int, n_actions: int) -> Tuple[Any, str]:
    """The feature matrix for ``choice`` and its support ("state" or
    "state-action")."""
    import scipy.sparse as sp

    if isinstance(choice, str):
        if choice == "state":
            return sp.identity(n_states, format="csr"), "state"
        if choice == "state-action":
            return sp.identity(n_states * n_actions, format="csr"), "state-action"
        raise ConfigError(
            f"features must be 'state', 'state-action' or an array, not {choice!r}"
        )
    rows = choice.shape[0] if hasattr(choice, "shape") else len(choice)
    if rows == n_states:
        return choice, "state"
    if rows == n_states * n_actions:
        return choice, "state-action"
    raise ModelError(
        f"features have {rows} rows; expected S = {n_states} (per state) or "
        f"S*A = {n_states * n_actions} (per state-action, rows s*A + a)"
    )


def _weights_for(features: Any, support: str, reward: np.ndarray) -> Optional[np.ndarray]:
    """Weights reproducing ``reward`` with ``features``, or ``None``."""
    import scipy.sparse as sp

    target = reward.reshape(-1) if support == "state-action" else None
    if support == "state":
        if not np.all(reward == reward[:, :1]):
            return None
        target = reward[:, 0]
    is_identity = (
        sp.issparse(features)
        and features.shape[0] == features.shape[1]
        and features.nnz == features.shape[0]
        and np.array_equal(features.tocsr().indices, np.arange(features.shape[0]))
        and np.all(features.tocsr().data == 1.0)
    )
    if is_identity:
        return np.array(target, dtype=np.float64)
    # The size is checked on the shape, before a sparse map is densified.
    rows, cols = np.shape(features)
    if rows * cols > _LSTSQ_MAX_ENTRIES:
        return None
    dense = features.toarray() if sp.issparse(features) else np.asarray(features, dtype=np.float64)
    w, *_ = np.linalg.lstsq(dense, target, rcond=None)
    scale = max(1.0, float(np.max(np.abs(target))) if target.size else 1.0)
    if float(np.max(np.abs(dense @ w - target), initial=0.0)) > 1e-12 * scale:
        return None
    return w


def from_gymnasium(model_cls: Any, env: Any, features: Any = "state",
                   start: Any = None) -> EnvModel:
    """See :meth:`irlf.Model.from_gymnasium`."""
    import scipy.sparse as sp

    base = getattr(env, "unwrapped", env)
    table = getattr(base, "P", None)
    if not isinstance(table, dict):
        raise Error(
            "from_gymnasium: the environment has no transition table env.unwrapped.P "
            "(a dict state -> action -> [(probability, next_state, reward, terminated), ...]), "
            "as gymnasium's toy-text environments have; build irlf.Model from arrays instead"
        )
    S = _discrete_size(base.observation_space, "observation")
    A = _discrete_size(base.action_space, "action")
    # Pass 1: the states an episode ends on entering.
    absorbing = np.zeros(S, dtype=bool)
    for s in range(S):
        for a in range(A):
            for entry in _entries(table, s, a):
                if entry[3]:
                    absorbing[entry[1]] = True
    rows: List[int] = []
    cols: List[int] = []
    vals: List[float] = []
    reward = np.zeros((S, A))
    for s in range(S):
        for a in range(A):
            r = s * A + a
            if absorbing[s]:
                rows.append(r)
                cols.append(s)
                vals.append(1.0)
                continue
            for p, nxt, rew, _ in _entries(table, s, a):
                rows.append(r)
                cols.append(nxt)
                vals.append(p)
                reward[s, a] += p * rew
    # Duplicate successors (a move into a wall listed twice) are summed.
    P = sp.csr_matrix((np.asarray(vals, dtype=np.float64), (rows, cols)), shape=(S * A, S))
    P.sum_duplicates()
    if start is None:
        start = getattr(base, "initial_state_distrib", None)
        if start is None:
            raise Error(
                "from_gymnasium: the environment has no initial_state_distrib; pass start= "
                "(a distribution over its states)"
            )
    from . import _float_array

    start = _float_array(start, "start", 1)
    phi, support = _features_for(features, S, A)
    spec = getattr(env, "spec", None) or getattr(base, "spec", None)
    horizon = getattr(spec, "max_episode_steps", None)
    return EnvModel(
        model=model_cls(P, phi, n_actions=A),
        reward=reward,
        start=start,
        horizon=None if horizon is None else int(horizon),
        absorbing=absorbing,
        weights=_weights_for(phi, support, reward),
    )


def _entries(table: dict, s: int, a: int) -> list:
    try:
        entries = table[s][a]
    except (KeyError, IndexError, TypeError):
        raise Error(f"from_gymnasium: env.unwrapped.P has no entry for state {s}, action {a}")
    out = []
    for i, e in enumerate(entries):
        if len(e) < 4:
            raise Error(
                f"from_gymnasium: P[{s}][{a}][{i}] = {e!r}; expected (probability, "
                "next_state, reward, terminated)"
            )
        p, nxt, rew, term = e[0], int(e[1]), float(e[2]), bool(e[3])
        if not np.isfinite(rew):
            raise ModelError(f"from_gymnasium: P[{s}][{a}][{i}] has reward {rew}")
        out.append((float(p), nxt, rew, term))
    return out


def from_seals(model_cls: Any, env: Any, features: Any = "observation") -> EnvModel:
    """See :meth:`irlf.Model.from_seals`."""
    base = env
    if not hasattr(base, "transition_matrix") and hasattr(env, "unwrapped"):
        base = env.unwrapped
    missing = [n for n in ("transition_matrix", "reward_matrix", "initial_state_dist")
               if not hasattr(base, n)]
    if missing:
        raise Error(
            f"from_seals: the environment has no {', '.join(missing)}; expected a seals "
            "TabularModelPOMDP or an object with transition_matrix (S, A, S), "
            "observation_matrix (S, O), reward_matrix, horizon, initial_state_dist"
        )
    T = np.asarray(base.transition_matrix)
    if T.ndim != 3 or T.shape[0] != T.shape[2]:
        raise ModelError(f"from_seals: transition_matrix has shape {T.shape}; expected (S, A, S)")
    S, A, _ = T.shape
    R = np.asarray(base.reward_matrix, dtype=np.float64)
    if R.shape == (S,):
        reward = np.repeat(R[:, None], A, axis=1)
    elif R.shape == (S, A):
        reward = R.copy()
    elif R.shape == (S, A, S):
        reward = np.einsum("sat,sat->sa", T.astype(np.float64), R)
    else:
        raise ModelError(
            f"from_seals: reward_matrix has shape {R.shape}; expected (S,), (S, A) or (S, A, S) "
            f"with S = {S}, A = {A}"
        )
    if not np.all(np.isfinite(reward)):
        raise ModelError("from_seals: reward_matrix has a value that is not finite")
    if isinstance(features, str) and features == "observation":
        if not hasattr(base, "observation_matrix"):
            raise Error("from_seals: the environment has no observation_matrix; pass features=")
        features = np.asarray(base.observation_matrix)
    from . import _float_array

    phi, support = _features_for(features, S, A)
    model = model_cls(T, phi)
    start = _float_array(base.initial_state_dist, "initial_state_dist", 1)
    horizon = getattr(base, "horizon", None)
    return EnvModel(
        model=model,
        reward=reward,
        start=start,
        horizon=None if horizon is None else int(horizon),
        absorbing=np.zeros(S, dtype=bool),
        weights=_weights_for(phi, support, reward),
    )


def _episode_parts(i: int, ep: Any) -> Tuple[Any, Any, Optional[bool]]:
    """Observations, actions and (when the episode says) whether it ended
    in a terminal state."""
    if hasattr(ep, "obs") and hasattr(ep, "acts"):
        return ep.obs, ep.acts, getattr(ep, "terminal", None)
    if isinstance(ep, dict):
        obs = next((ep[k] for k in ("observations", "obs", "states") if k in ep), None)
        acts = next((ep[k] for k in ("actions", "acts") if k in ep), None)
        if obs is None or acts is None:
            raise Error(
                f"episode {i}: a dict episode needs 'observations' (or 'obs', 'states') and "
                f"'actions' (or 'acts'); it has {sorted(ep)}"
            )
        return obs, acts, ep.get("terminal")
    if isinstance(ep, (tuple, list)) and len(ep) == 2:
        return ep[0], ep[1], None
    raise Error(
        f"episode {i}: expected an (observations, actions) pair, a dict or an imitation "
        f"Trajectory, got {type(ep).__name__}"
    )


def _indices_1d(i: int, x: Any, what: str) -> np.ndarray:
    a = np.asarray(x)
    if a.ndim != 1:
        raise Error(
            f"episode {i}: {what} have shape {a.shape}; expected a 1-D array of "
            f"{'state' if what == 'observations' else 'action'} indices (a tabular "
            "environment's observations are its state numbers)"
        )
    if a.size and a.dtype.kind not in "iu":
        if a.dtype.kind == "f" and np.all(a == np.round(a)):
            a = a.astype(np.int64)
        else:
            raise Error(f"episode {i}: {what} must be integers, got dtype {a.dtype}")
    return a.astype(np.int64)


def from_episodes(model: Any, episodes: Any, horizon: Any = None, pad: str = "absorb",
                  pad_action: int = 0, discount: float = 1.0, check: bool = True):
    """See :meth:`irlf.Demonstrations.from_episodes`."""
    from . import Demonstrations, _count

    if pad not in ("absorb", "error"):
        raise ConfigError(f"pad must be 'absorb' or 'error', not {pad!r}")
    try:
        episodes = list(episodes)
    except TypeError:
        raise Error(f"episodes: expected a list of episodes, got {type(episodes).__name__}")
    if not episodes:
        raise Error("episodes: the list is empty")
    S, A = model.n_states, model.n_actions
    pad_action = _count(pad_action, "pad_action")
    if pad_action >= A:
        raise ConfigError(f"pad_action = {pad_action} is not one of the model's {A} actions")
    parts = []
    for i, ep in enumerate(episodes):
        obs, acts, _ = _episode_parts(i, ep)
        obs = _indices_1d(i, obs, "observations")
        acts = _indices_1d(i, acts, "actions")
        T = len(acts)
        if T == 0:
            raise Error(f"episode {i} has no actions")
        if len(obs) not in (T, T + 1):
            raise Error(
                f"episode {i}: {len(obs)} observations for {T} actions; expected {T} "
                f"(the states acted in) or {T + 1} (with the state after the last action)"
            )
        for what, x, n in (("observation", obs, S), ("action", acts, A)):
            bad = np.flatnonzero((x < 0) | (x >= n))
            if bad.size:
                j = int(bad[0])
                raise ModelError(
                    f"episode {i}: {what} {j} is {int(x[j])}, not one of the model's {n} "
                    f"{what.replace('observation', 'state')}s"
                )
        parts.append((obs, acts))
    h = max(len(a) for _, a in parts) if horizon is None else _count(horizon, "horizon")
    if h < 1:
        raise ConfigError("horizon must be at least 1")
    states = np.empty((len(parts), h), dtype=np.int64)
    actions = np.empty((len(parts), h), dtype=np.int64)
    for i, (obs, acts) in enumerate(parts):
        T = len(acts)
        if T > h:
            raise Error(
                f"episode {i} has {T} actions, more than the horizon {h}; pass a larger "
                "horizon or cut the episode"
            )
        if check and len(obs) == T + 1:
            p = model.probability(int(obs[T - 1]), int(acts[T - 1]), int(obs[T]))
            if p <= 0.0:
                raise ModelError(
                    f"episode {i}: its last step (state {int(obs[T - 1])}, action "
                    f"{int(acts[T - 1])}) reaches state {int(obs[T])}, which the model gives "
                    "probability 0"
                )
        states[i, :T] = obs[:T]
        actions[i, :T] = acts
        if T < h:
            if pad == "error":
                raise Error(
                    f"episode {i} has {T} actions, fewer than the horizon {h} "
                    "(pad='absorb' extends an episode that ends in an absorbing state)"
                )
            if len(obs) != T + 1:
                raise Error(
                    f"episode {i} has {T} actions, fewer than the horizon {h}, and no "
                    "final observation to pad with: give the state after the last action "
                    f"({T + 1} observations), or pad='error'"
                )
            last = int(obs[T])
            if model.probability(last, pad_action, last) < 1.0 - 1e-9:
                raise ModelError(
                    f"episode {i} has {T} actions, fewer than the horizon {h}, and ends in "
                    f"state {last}, which is not absorbing under action {pad_action} "
                    "(P(s | s, a) < 1): it was cut short, not ended; drop it or pass a "
                    "horizon it fills"
                )
            states[i, T:] = last
            actions[i, T:] = pad_action
    return Demonstrations.from_trajectories(model, states, actions, discount=discount,
                                            check=check)
