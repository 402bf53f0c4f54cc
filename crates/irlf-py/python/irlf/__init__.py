"""MCE IRL and inverse reinforcement learning from failure (IRLF), in Rust.

Shiarlis, Messias & Whiteson, *Inverse Reinforcement Learning from Failure*
(AAMAS 2016). The algorithms are the Rust crates of irlf-rs; this package
converts NumPy and SciPy inputs, releases the GIL while Rust computes, and
raises :class:`irlf.Error` (a ``ValueError``) for anything malformed.

Conventions (as in the Rust crates): a transition is a CSR matrix of shape
``(S*A, S)`` with rows ``s*A + a``; features are ``(S, K)`` (per state) or
``(S*A, K)`` (per state-action); a time-indexed policy of horizon ``h``
counts ``h`` state-action pairs, ``probs[t, s, a] = pi_t(a | s)``.

>>> import irlf, numpy as np
>>> model, w_d, w_f = irlf.builtin("factory")
>>> pol = model.plan(w_d, horizon=15)
>>> pol.probs.shape
(15, 512, 10)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Optional, Tuple, Union

import os
import warnings

import numpy as np

from . import _irlf
from ._irlf import ConfigError, Error, ModelError, Policy

__all__ = [
    "Annealed",
    "ConfigError",
    "Demonstrations",
    "EnvModel",
    "Error",
    "FitFailureWarning",
    "IRLF",
    "MaxEntIRL",
    "Model",
    "ModelError",
    "Policy",
    "SocialNav",
    "builtin",
    "socialnav",
]

from ._convert import (  # noqa: F401  (the native module calls two of them)
    _count,
    _csr_parts,
    _dense_to_csr,
    _float_array,
    _index_array,
    _is_sparse,
    _low_precision,
    _renormalised,
    _stochastic_rows,
    _trajectory_array,
)


class Model:
    """An MDP: a validated sparse transition and a feature map.

    ``transition`` is a SciPy sparse matrix (CSR, CSC, COO, or a sparse
    array) or a dense array of shape ``(S*A, S)`` (rows ``s*A + a``), or a
    dense ``(S, A, S)``; ``features`` a dense ``(S, K)`` / ``(S*A, K)`` array
    or a SciPy sparse matrix of that shape. Every row must sum to one
    (within 1e-9): a violation is an :class:`irlf.ModelError` naming the
    state, the action and the sum.
    """

    def __init__(self, transition: Any, features: Any, n_actions: Optional[int] = None):
        if _is_sparse(transition):
            low = _low_precision(transition.dtype)
            indptr, indices, data, shape = _csr_parts(transition, "transition")
            if n_actions is None:
                raise Error("n_actions is needed with a (S*A, S) transition")
        else:
            low = _low_precision(np.asarray(transition).dtype)
            t = _float_array(transition, "transition")
            if t.ndim == 3:
                if n_actions is not None and n_actions != t.shape[1]:
                    raise Error(f"n_actions = {n_actions} but the transition has shape {t.shape}")
                n_actions = t.shape[1]
                t = t.reshape(t.shape[0] * t.shape[1], t.shape[2])
            elif t.ndim != 2 or n_actions is None:
                raise Error(
                    f"transition: expected (S*A, S) with n_actions, or (S, A, S); got shape {t.shape}"
                )
            indptr, indices, data = _dense_to_csr(t)
            shape = t.shape
        if n_actions is None or int(n_actions) < 1:
            raise Error(f"n_actions must be a positive integer, got {n_actions!r}")
        n_actions = int(n_actions)
        rows, n_states = shape
        if rows != n_states * n_actions:
            raise Error(
                f"transition has shape {shape}; with {n_actions} actions it must be "
                f"({n_states * n_actions}, {n_states}) (rows s*A + a)"
            )
        if low:
            A_ = n_actions
            data = _renormalised(
                data, np.repeat(np.arange(rows), np.diff(indptr)), rows, "transition",
                lambda r: f"row (state {r // A_}, action {r % A_})")
        if _is_sparse(features):
            fp, fi, fd, fshape = _csr_parts(features, "features")
            self._native = _irlf.Model(
                n_states, n_actions, indptr, indices, data,
                features_csr=(fp, fi, fd), n_features=fshape[1],
            )
        else:
            f = _float_array(features, "features", 2)
            self._native = _irlf.Model(n_states, n_actions, indptr, indices, data, features_dense=f)

    @classmethod
    def _wrap(cls, native: Any) -> "Model":
        m = cls.__new__(cls)
        m._native = native
        return m

    @classmethod
    def from_bundle(cls, path: "str | os.PathLike[str]", max_decoded_bytes: "int | None" = None) -> "Model":
        """A model from an ``.npz`` bundle of the ``irlf`` command
        (``docs/file-formats.md``), read by the command's own loader: every
        ``.npy`` header is checked against the others before any array is
        decoded, each array within its declared size, the arrays together
        within ``max_decoded_bytes`` (default: ``IRLF_MAX_DECODED_BYTES``,
        else 4 GiB). A malformed, truncated or oversized file is an
        :class:`irlf.ModelError` naming the file and what is wrong."""
        return cls._wrap(_irlf.read_bundle(os.fspath(path), max_decoded_bytes))

    @classmethod
    def from_gymnasium(cls, env: Any, features: Any = "state", start: Any = None) -> "EnvModel":
        """A model from a gymnasium environment with a transition table
        ``env.unwrapped.P`` (``FrozenLake``, ``CliffWalking``, ``Taxi`` and
        other toy-text environments: ``P[s][a]`` a list of ``(probability,
        next_state, reward, terminated)``). Returns an :class:`EnvModel`:
        the model, the expected reward ``E[r | s, a]``, the start
        distribution (``env.unwrapped.initial_state_distrib``, or ``start``),
        the horizon (``env.spec.max_episode_steps``), the absorbing states
        and the true weights where the features can express the reward.

        Duplicate successors are summed; a state that any ``terminated``
        transition enters becomes absorbing (every action stays there, with
        reward 0), since the episode ends on entering it. ``features`` is
        ``"state"`` (one-hot per state), ``"state-action"`` (one-hot per
        state-action pair) or an array / SciPy matrix of ``(S, K)`` or
        ``(S*A, K)``."""
        return _adapters.from_gymnasium(cls, env, features, start)

    @classmethod
    def from_seals(cls, env: Any, features: Any = "observation") -> "EnvModel":
        """A model from a seals tabular environment (``TabularModelPOMDP``:
        ``CliffWorld``, ``Random``, ...) or any object with
        ``transition_matrix`` ``(S, A, S)``, ``reward_matrix`` (``(S,)``,
        ``(S, A)`` or ``(S, A, S)``), ``initial_state_dist``, ``horizon`` and
        ``observation_matrix`` ``(S, O)``, the default features (per state).
        float32 matrices, as seals ships them, are checked row by row
        within float32 rounding and renormalised in float64. Returns an
        :class:`EnvModel` (no state is made absorbing: seals episodes run
        their horizon)."""
        return _adapters.from_seals(cls, env, features)

    @property
    def n_states(self) -> int:
        return self._native.n_states

    @property
    def n_actions(self) -> int:
        return self._native.n_actions

    @property
    def n_features(self) -> int:
        return self._native.n_features

    @property
    def nnz(self) -> int:
        """Stored transition entries (both factors' for a factored model)."""
        return self._native.nnz

    @property
    def nnz_equivalent(self) -> int:
        """Entries of the transition as a CSR matrix (for a factored model,
        the product's, which it never stores)."""
        return self._native.nnz_equivalent

    @property
    def kind(self) -> str:
        """``"csr"``, or ``"factored"`` for a product of a robot factor and a
        person factor (the social-navigation domain's), never materialised
        unless :meth:`transition_matrix` is asked for."""
        return self._native.kind

    @property
    def support(self) -> str:
        """``"per-state"`` or ``"per-state-action"``: what the feature rows index."""
        return self._native.support

    def transition_matrix(self) -> Any:
        """The transition as a SciPy CSR matrix ``(S*A, S)``, rows
        ``s*A + a`` (for a factored model the product is built: the
        810,000-state navigation model has 298.3 million entries, 3.6 GB in
        SciPy)."""
        import scipy.sparse as sp

        ip, ix, d = self._native.transition_csr()
        s, a = self.n_states, self.n_actions
        return sp.csr_matrix((d, ix, ip), shape=(s * a, s))

    def feature_matrix(self) -> Any:
        """The features as a SciPy CSR matrix ``(S, K)`` or ``(S*A, K)``
        (as :attr:`support` says)."""
        import scipy.sparse as sp

        ip, ix, d = self._native.features_csr()
        return sp.csr_matrix((d, ix, ip), shape=(len(ip) - 1, self.n_features))

    def __repr__(self) -> str:
        return (
            f"irlf.Model({self.n_states} states, {self.n_actions} actions, "
            f"{self.n_features} {self._native.support} features, {self.nnz} "
            f"{'factor entries' if self.kind == 'factored' else 'transitions'})"
        )

    def plan(self, weights: Any, horizon: int = 15, discount: float = 1.0,
             stationary: bool = False) -> Policy:
        """Soft value iteration for ``R = weights . phi`` (eq. 18): a
        time-indexed policy of ``horizon`` steps, or a stationary one from
        ``horizon`` discounted sweeps."""
        return self._native.plan(_float_array(weights, "weights", 1), _count(horizon, "horizon"),
                                 float(discount), bool(stationary))

    def probability(self, state: int, action: int, next_state: int) -> float:
        """``P(next_state | state, action)``."""
        return self._native.probability(_count(state, "state"), _count(action, "action"),
                                        _count(next_state, "next_state"))

    def reward(self, weights: Any) -> np.ndarray:
        """``R = weights . phi``: ``(S,)`` for per-state features, ``(S, A)``
        for per-state-action ones."""
        r = self._native.reward(_float_array(weights, "weights", 1))
        return r.reshape(self.n_states, self.n_actions) if self.support == "per-state-action" else r

    def evaluate(self, policy: Policy, weights_or_reward: Any, start: Any) -> Any:
        """The expected return of ``policy`` from ``start`` over its horizon,
        ``sum_t E[gamma^t R(s_t, a_t)]`` (``gamma`` the policy's discount):
        for weights ``(K,)`` it is ``weights . mu`` (eq. 4), for a reward
        table ``(S, A)`` (or ``(S, 1)`` for a reward per state) the
        visitation times the table. A float, or ``(M,)`` from several
        starts ``(M, S)``."""
        r = _float_array(weights_or_reward, "weights_or_reward")
        if r.ndim == 1:
            if r.shape[0] != self.n_features:
                raise Error(
                    f"weights_or_reward: a 1-D array is weights and must have the model's "
                    f"{self.n_features} features, got {r.shape[0]}; give a reward table as "
                    f"(S, A) = ({self.n_states}, {self.n_actions}), or (S, 1) per state"
                )
            v = self.feature_expectations(policy, start) @ r
        elif r.ndim == 2 and r.shape[0] == self.n_states and r.shape[1] in (1, self.n_actions):
            table = np.broadcast_to(r, (self.n_states, self.n_actions)).reshape(-1)
            v = self.visitation(policy, start) @ table
        else:
            raise Error(
                f"weights_or_reward has shape {r.shape}; expected weights ({self.n_features},) "
                f"or a reward table ({self.n_states}, {self.n_actions}) or ({self.n_states}, 1)"
            )
        return float(v) if np.ndim(v) == 0 else v

    def state_marginals(self, policy: Policy, start: Any) -> np.ndarray:
        """``P(s_t = s)`` for ``t = 0, ..., h``: ``(h + 1, S)`` from a start
        distribution ``(S,)`` (``(M, h + 1, S)`` from several); row ``t < h``
        is the distribution the policy acts in at step ``t``, row ``h`` the
        one after its last action (so ``marginals[-1, goal].sum()`` is the
        probability of ending in ``goal``, of having reached it if it is
        absorbing). Undiscounted; the visitation is the sum of rows
        ``0 .. h-1`` spread over the actions."""
        p, one = self._starts(start)
        m = self._native.state_marginals(policy, p)
        return m[0] if one else m

    def release_memory(self) -> None:
        """Frees the buffers the model keeps from its last dropped policy
        and its last forward pass.

        When Python drops a policy of this model (its arrays keep it alive
        until they are gone too), the model keeps its buffers and the next
        ``plan`` of the same horizon writes into them instead of asking the
        system for ``h x S x A`` fresh values; at most one policy's buffers
        are kept, for as long as the model lives. The forward pass's
        workspace (``4 x S x M`` scatter values for ``M`` start
        distributions, and a few smaller buffers) is kept the same way
        between calls of ``feature_expectations`` and ``visitation``. Both
        count in ``spare_bytes``."""
        self._native.release_memory()

    @property
    def spare_bytes(self) -> int:
        """Bytes held by the buffers kept from the last dropped policy and
        the last forward pass."""
        return self._native.spare_bytes

    def _starts(self, start: Any) -> Tuple[np.ndarray, bool]:
        p = _float_array(start, "start")
        if p.ndim == 1:
            return p.reshape(1, -1), True
        if p.ndim == 2:
            return p, False
        raise Error(f"start: expected (S,) or (M, S), got shape {p.shape}")

    def feature_expectations(self, policy: Policy, start: Any) -> np.ndarray:
        """``mu`` (eq. 6) of ``policy`` from ``start`` (``(S,)`` summing to
        one: ``(K,)``; or several, ``(M, S)``: ``(M, K)``)."""
        p, one = self._starts(start)
        mu = self._native.feature_expectations(policy, p)
        return mu[0] if one else mu

    def visitation(self, policy: Policy, start: Any) -> np.ndarray:
        """State-action visitation ``sum_t P(s_t = s, a_t = a)``, ``(S*A,)``
        (or ``(M, S*A)`` from several starts)."""
        p, one = self._starts(start)
        d = self._native.visitation(policy, p)
        return d[0] if one else d


class Demonstrations:
    """Demonstrations: empirical feature expectations ``mu~`` and a start
    distribution, given directly or computed from trajectories."""

    def __init__(self, feature_expectations: Any, start: Any):
        self._mu = _float_array(feature_expectations, "feature_expectations", 1)
        self._start = _float_array(start, "start", 1)
        self._native = None

    @classmethod
    def from_trajectories(cls, model: Model, states: Any, actions: Any,
                          discount: float = 1.0, check: bool = True) -> "Demonstrations":
        """From integer ``states`` and ``actions`` of shape ``(N, T)`` (or
        lists of equal-length lists): ``mu~`` by eq. (5), the start
        distribution of the first states. With ``check`` (the default) a
        step the model gives probability zero raises :class:`ModelError`
        naming trajectory, step, state, action and successor; pass
        ``check=False`` for data the model is known not to cover."""
        d = cls.__new__(cls)
        d._native = _irlf.Demonstrations.from_trajectories(
            model._native, _trajectory_array(states, "states"),
            _trajectory_array(actions, "actions"), float(discount), bool(check))
        d._mu = d._native.feature_expectations
        d._start = d._native.start
        return d

    @classmethod
    def from_episodes(cls, model: Model, episodes: Any, horizon: Optional[int] = None,
                      pad: str = "absorb", pad_action: int = 0, discount: float = 1.0,
                      check: bool = True) -> "Demonstrations":
        """From a list of episodes of any lengths, each an ``(observations,
        actions)`` pair (gymnasium-style, as collected by stepping an
        environment), a dict with ``"observations"`` / ``"obs"`` and
        ``"actions"`` / ``"acts"``, or an imitation ``Trajectory``.

        Observations are state indices: as many as the actions (the states
        acted in) or one more (the state after the last action, as
        gymnasium and imitation record it; its step is checked against the
        model too). ``horizon`` (default: the longest episode) is the
        length every episode is brought to: with ``pad="absorb"`` a shorter
        episode is extended in its final state with ``pad_action``, which
        the model must make absorbing there (``P(s | s, a) = 1``: the
        episode ended, it was not cut short); ``pad="error"`` refuses it.
        A longer episode, an episode with no actions, mismatched lengths,
        observations that are not state indices (one-hot vectors, say) or
        indices outside the model are :class:`irlf.Error` naming the episode
        and what is wrong."""
        return _adapters.from_episodes(model, episodes, horizon, pad, pad_action,
                                       discount, check)

    @property
    def feature_expectations(self) -> np.ndarray:
        return self._mu

    @property
    def start(self) -> np.ndarray:
        return self._start

    def _for(self, model: Model) -> Any:
        if self._native is not None:
            return self._native
        return _irlf.Demonstrations.from_expectations(model._native, self._mu, self._start)


@dataclass(frozen=True)
class Annealed:
    """``lambda`` annealed: from ``initial``, times ``decay`` per iteration,
    never below ``min`` (Algorithm 1)."""

    initial: float
    decay: float
    min: float


Callback = Callable[[Dict[str, Any]], Optional[bool]]


class FitFailureWarning(UserWarning):
    """A fit stopped because it cannot succeed: the demonstrations' feature
    expectations are out of the model's reach (the dual is unbounded
    below), or the iteration diverged. The message names the cause and the
    remedy; the learner's ``failure_`` holds it too."""


class _Learner:
    def __init__(self, horizon: int = 15, learning_rate: float = _irlf.DEFAULT_LEARNING_RATE,
                 max_iter: int = 60,
                 tol: float = 0.0, optimizer: str = "fixed", discount: float = 1.0,
                 dual_tol: float = 0.0, max_planner_calls: Optional[int] = None,
                 adam: Tuple[float, float, float, float] = (0.1, 0.9, 0.999, 1e-8),
                 callback: Optional[Callback] = None, l2: float = 0.0,
                 return_last: bool = False, adam_relative: Optional[bool] = None,
                 max_memory: Optional[int] = None):
        self.horizon = horizon
        self.learning_rate = learning_rate
        self.max_iter = max_iter
        self.tol = tol
        self.optimizer = optimizer
        self.discount = discount
        self.dual_tol = dual_tol
        self.max_planner_calls = max_planner_calls
        self.adam = adam
        self.callback = callback
        self.l2 = l2
        self.return_last = return_last
        self.adam_relative = adam_relative
        self.max_memory = max_memory

    def _fit(self, model: Model, demos: Demonstrations,
             kinds: List[Tuple[str, Demonstrations, Tuple[float, float, float]]]) -> Any:
        """Fits MCE IRL (no ``kinds``) or IRLF with one ``(name,
        demonstrations, lambda schedule)`` per kind of failure."""
        if not isinstance(model, Model):
            raise Error(f"model: expected an irlf.Model, got {type(model).__name__}")
        out = _irlf.fit(
            model._native, demos._for(model),
            [(name, f._for(model), lam) for name, f, lam in kinds],
            _count(self.horizon, "horizon"), float(self.learning_rate),
            _count(self.max_iter, "max_iter"), float(self.tol),
            float(self.dual_tol), self.max_planner_calls, str(self.optimizer),
            tuple(float(x) for x in self.adam), float(self.discount), self.callback,
            float(self.l2), bool(self.return_last),
            None if self.adam_relative is None else bool(self.adam_relative),
            None if self.max_memory is None else int(self.max_memory),
        )
        self._model = model
        self.weights_ = out["weights"]
        self.history_ = out["history"]
        self.stop_ = out["stop"]
        self.stop_reason_ = out["stop_reason"]
        self.failure_ = out["failure"]
        self.best_iter_ = out["best_iteration"]
        self.returned_iter_ = out["returned_iteration"]
        self.planner_calls_ = out["planner_calls"]
        self.policy_ = out["policy"]
        self.n_iter_ = len(self.history_["iteration"])
        if self.failure_ is not None:
            warnings.warn(self.failure_, FitFailureWarning, stacklevel=3)
        return out

    @property
    def planning_weights_(self) -> np.ndarray:
        """The weights the learned policy plans with: ``weights_`` for MCE
        IRL, ``weights_ + weights_failure_`` (``w^D + w^F``, Algorithm 1)
        for IRLF."""
        if not hasattr(self, "weights_"):
            raise AttributeError("planning_weights_ is set by fit()")
        wf = getattr(self, "weights_failure_", None)
        if isinstance(wf, dict):
            w = self.weights_
            for w_k in wf.values():
                w = w + w_k
            return w
        return self.weights_ if wf is None else self.weights_ + wf

    @property
    def reward_(self) -> np.ndarray:
        """The learned reward ``planning_weights_ . phi`` on the fitted
        model: ``(S,)`` or ``(S, A)`` (as :meth:`Model.reward`)."""
        if not hasattr(self, "weights_"):
            raise AttributeError("reward_ is set by fit()")
        return self._model.reward(self.planning_weights_)


class MaxEntIRL(_Learner):
    """Maximum causal entropy IRL (eqs. 13-19): ``fit(model, demos)`` learns
    ``weights_``; ``history_`` holds one entry per iteration (arrays
    ``feature_mismatch``, ``gradient_norm``, ``gradient_max``, ``dual``, ``planner_calls``,
    ``weights``). ``optimizer``: ``"fixed"`` (the paper's step
    ``learning_rate``), ``"adam"`` (``adam = (step, beta1, beta2,
    epsilon)``; the step is in units of the initial gradient's max-norm
    for IRLF and absolute for MCE IRL, or as ``adam_relative=True`` /
    ``False`` says) or ``"lbfgs"``. ``callback(info)`` is
    called after every iteration; returning ``False`` stops the fit.
    ``l2 > 0`` adds ``(l2/2)|w|^2`` to the dual (a minimiser always exists,
    where ``mu_pi - mu~ = -l2 w``). The fit returns its best iterate by
    gradient (``best_iter_``; ``return_last=True`` for the last);
    ``stop_`` says why it stopped (``stop_reason_`` in one word), and a fit
    that cannot succeed (``"unbounded"``, ``"diverged"``) sets ``failure_``
    and warns with :class:`FitFailureWarning`. A fit whose feature-sized
    vectors (the weights of every iterate among them) would exceed
    ``max_memory`` bytes (default: the ``IRLF_MAX_MEMORY`` variable, else the
    memory the machine has available) raises ``MemoryError`` before it
    allocates them."""

    def fit(self, model: Model, demos: Demonstrations) -> "MaxEntIRL":
        self._fit(model, demos, [])
        return self


Schedule = Union[float, Annealed]


def _schedule(lam: Schedule) -> Tuple[float, float, float]:
    """``lam`` as ``(initial, decay, min)``."""
    if isinstance(lam, Annealed):
        spec = (float(lam.initial), float(lam.decay), float(lam.min))
        return (spec[0], 1.0, spec[0]) if spec[1] == 1.0 else spec
    return (float(lam), 1.0, float(lam))


class IRLF(_Learner):
    """IRL from failure (Algorithm 1): ``fit(model, demos, failures)``
    learns ``weights_`` (``w^D``) and ``weights_failure_`` (``w^F``, eq. 38)
    with ``lam`` fixed or :class:`Annealed`.

    ``failures`` is one :class:`Demonstrations` (the paper's pooled set),
    or several kinds of failure: a list (kinds named by their index) or a
    dict ``{name: Demonstrations}``. Each kind gets its own ``w^{F_k} =
    (mu_pi|F_k - mu~^{F_k}) / lambda_k``, from its own start distribution,
    and the planner's reward is ``(w^D + sum_k w^{F_k}) . phi``;
    ``weights_failure_`` is then a dict by name, and ``history_
    ["failure_kinds"]`` holds each kind's ``lambda``, ``weights_norm`` and
    ``mismatch`` per iteration. ``lam`` is one schedule for every kind or a
    dict by name. With one feature map, kinds of equal size at ``lam =
    K lambda`` follow pooled IRLF at ``lambda`` (the per-kind terms add up
    to the pooled one; the Rust crate ``irlf``'s docs derive it)."""

    def __init__(self, *args: Any, lam: Union[Schedule, Dict[Any, Schedule]] = _irlf.DEFAULT_LAMBDA,
                 **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.lam = lam

    def fit(self, model: Model, demos: Demonstrations,
            failures: Union[Demonstrations, List[Demonstrations], Dict[Any, Demonstrations]]
            ) -> "IRLF":
        if isinstance(failures, Demonstrations):
            if isinstance(self.lam, dict):
                raise Error("lam: a dict of schedules needs failures by kind (a list or a dict)")
            kinds = [("failed", failures, _schedule(self.lam))]
            keys: List[Any] = []
        else:
            named = dict(enumerate(failures)) if isinstance(failures, (list, tuple)) else failures
            if not isinstance(named, dict) or not named:
                raise Error("failures: expected Demonstrations, or a non-empty list or dict of "
                            f"Demonstrations, got {type(failures).__name__}")
            keys = list(named)
            if isinstance(self.lam, dict):
                missing = [k for k in keys if k not in self.lam]
                extra = [k for k in self.lam if k not in named]
                if missing or extra:
                    raise Error(f"lam: the dict of schedules must name every kind of failure "
                                f"once (missing {missing}, unknown {extra})")
                lams = {k: _schedule(self.lam[k]) for k in keys}
            else:
                lams = {k: _schedule(self.lam) for k in keys}
            for k, f in named.items():
                if not isinstance(f, Demonstrations):
                    raise Error(f"failures[{k!r}]: expected irlf.Demonstrations, got "
                                f"{type(f).__name__}")
            kinds = [(str(k), named[k], lams[k]) for k in keys]
            if len({name for name, _, _ in kinds}) != len(kinds):
                raise Error("failures: two kinds have the same name once written as text")
        out = self._fit(model, demos, kinds)
        if keys:
            by_name = out["weights_failure"]
            if len(keys) == 1:
                by_name = {kinds[0][0]: by_name}
            self.weights_failure_ = {k: by_name[str(k)] for k in keys}
            per_kind = self.history_["failure_kinds"]
            self.history_["failure_kinds"] = {k: per_kind[str(k)] for k in keys}
            wf = self.history_["weights_failure"]
            if not isinstance(wf, dict):
                wf = {kinds[0][0]: wf}
            self.history_["weights_failure"] = {k: wf[str(k)] for k in keys}
        else:
            self.weights_failure_ = out["weights_failure"]
        return self


from . import _adapters  # noqa: E402  (uses Model and Demonstrations above)
from ._adapters import EnvModel  # noqa: E402
from ._domains import SocialNav, builtin, socialnav  # noqa: E402
