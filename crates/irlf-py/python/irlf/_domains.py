"""The built-in domains: :func:`builtin` (the paper's gridworld, Factory and
social navigation as ``(model, w_d, w_f)``) and :class:`SocialNav`, the
social-navigation domain with its runs, rollouts and ground truth."""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import numpy as np

from . import Demonstrations, Model, _irlf
from ._convert import _index_array
from ._irlf import ConfigError, Policy


def builtin(name: str, scenario: Optional[str] = None, *, preset: str = "full",
            seed: int = 2016, cache_dir: Optional[str] = None
            ) -> Tuple[Model, np.ndarray, np.ndarray]:
    """A built-in domain with its ground-truth weights: ``("grid",
    "contrasting" | "overlapping" | "complementary")`` (section 4.1),
    ``"factory"`` (section 4.2) or ``"socialnav"`` (section 4.3's synthetic
    stand-in; ``preset``, ``seed`` and ``cache_dir`` apply to it alone, see
    :func:`socialnav`). Returns ``(model, w_d, w_f)``.

    The social-navigation ground truth is learned by MCE IRL on the
    generated runs unless ``cache_dir`` holds it already: on two cores
    about 9 s for the quick preset and 70 s for the full one (810,000
    states)."""
    if name == "socialnav":
        if scenario not in (None, "socialnav"):
            raise ConfigError(
                f"the socialnav domain has one scenario, 'socialnav', not {scenario!r}")
        nav = socialnav(preset, seed=seed)
        w_d, w_f = nav.ground_truth(cache_dir)
        return nav.model, w_d, w_f
    if (preset, seed, cache_dir) != ("full", 2016, None):
        raise ConfigError(f"preset, seed and cache_dir apply to 'socialnav' only, not {name!r}")
    native, w_d, w_f = _irlf.builtin(name, scenario)
    return Model._wrap(native), w_d, w_f


class SocialNav:
    """The social-navigation domain of section 4.3 on its synthetic
    stand-in (``docs/domains/socialnav.md`` in the repository): a robot
    crossing a 5 m x 5 m room with a standing or walking person, its
    factored model counted from generated runs, 1,401 binary state-action
    features, and the runs themselves. Made by :func:`socialnav`.

    ``model`` is an :class:`irlf.Model` on the factored transition (it plans,
    computes feature expectations and fits like any other); ``horizon`` is
    the runs' and the planners' ``h`` (30); :meth:`demonstrations` and
    :meth:`failures` give D and F; :meth:`ground_truth` the weights
    ``w^D*``, ``w^F*`` the reproduction evaluates against."""

    def __init__(self, native: Any):
        self._native = native
        self.model = Model._wrap(native.model)

    @property
    def horizon(self) -> int:
        return self._native.horizon

    @property
    def grid(self) -> int:
        """Cells per side (15 full, 9 quick)."""
        return self._native.grid

    @property
    def seed(self) -> int:
        return self._native.seed

    @property
    def target_region(self) -> list:
        """The robot cells of the target region R_T (cell centres within
        0.5 m of the target: the 3 x 3 block on the full grid, the target's
        cell on the quick one). "At the target" means this everywhere."""
        return list(self._native.target_region)

    @property
    def target_states(self) -> np.ndarray:
        """The states whose robot cell is in the target region (states are
        numbered ``s = r * n_P + p``: robot cell ``r``, person state ``p``),
        int64, increasing."""
        n_p = self._native.n_person_states
        return np.concatenate([np.arange(r * n_p, (r + 1) * n_p, dtype=np.int64)
                               for r in self._native.target_region])

    @property
    def learning_rate(self) -> Optional[float]:
        """The protocol learners' fixed step, or ``None`` when the
        reproduction chooses it from the data (``summary.json`` records
        the choice)."""
        return self._native.learning_rate

    @property
    def ground_truth_iterations(self) -> int:
        """Iterates at most of each ground-truth fit."""
        return self._native.ground_truth_iterations

    @property
    def ground_truth_planner_calls(self) -> int:
        """Planner calls at most of each ground-truth fit."""
        return self._native.ground_truth_planner_calls

    @property
    def ground_truth_tolerance(self) -> float:
        """A ground-truth fit has converged at this max-norm (penalised)
        gradient."""
        return self._native.ground_truth_tolerance

    @property
    def ground_truth_l2(self) -> float:
        """The ground-truth fits' L2 penalty (without one D's dual is
        unbounded below: no policy of the counted model reproduces D)."""
        return self._native.ground_truth_l2

    def runs(self, which: str = "d") -> Tuple[np.ndarray, np.ndarray]:
        """``(states, actions)`` of the successful runs (``"d"``) or the
        failed ones (``"f"``), each an int64 array ``(N, horizon)``."""
        if which == "d":
            return self._native.runs_d()
        if which == "f":
            return self._native.runs_f()
        raise ConfigError(f"which must be 'd' or 'f', not {which!r}")

    def run_kinds(self, which: str = "d") -> list:
        """What each run demonstrates, in the order of :meth:`runs`:
        ``"expert"`` for D; ``"run_into"``, ``"follow"`` or ``"block"`` (the
        three failures) for F."""
        return self._native.run_kinds(which)

    def demonstrations(self) -> "Demonstrations":
        """D as :class:`Demonstrations` (``mu~`` by eq. 5 and the runs'
        start distribution), checked against the model: every demonstrated
        step of D and F has non-zero probability in it."""
        return Demonstrations.from_trajectories(self.model, *self.runs("d"))

    def failures(self) -> "Demonstrations":
        """F as :class:`Demonstrations`."""
        return Demonstrations.from_trajectories(self.model, *self.runs("f"))

    def draw_starts(self, n: int, seed: Optional[int] = None) -> np.ndarray:
        """``n`` start states (int64) from the simulator's start distribution
        (robot on the left, a stander or a walker), drawn from ``seed``
        (default: the domain's) as the protocol draws them:
        ``draw_starts(100)`` are the reproduction's 100 test starts."""
        return self._native.draw_starts(int(n), self.seed if seed is None else int(seed))

    def behaviour(self, policy: Policy, starts: Any, per_start: int = 20,
                  seed: int = 0) -> Dict[str, Any]:
        """What ``policy`` does from each of ``starts``: ``per_start`` seeded
        rollouts in the model. A dict of per-start arrays (``reach``,
        ``contact``, ``walker_path``, ``reach_without_contact``: rates over
        the rollouts; ``min_distance_m``: the mean closest robot-person
        distance) and ``summary``, their means (``reach_rate``,
        ``contact_rate``, ... as in the reproduction's ``summary.json``)."""
        return self._native.behaviour(policy, _index_array(starts, "starts", 1),
                                      int(per_start), int(seed))

    def ground_truth(self, cache_dir: Optional[str] = None,
                     with_info: bool = False) -> Any:
        """``(w_d, w_f)``: MCE IRL with L-BFGS on D and on F from ``w = 0``
        with the settings' L2 penalty, to their tolerance or budget, exactly
        as ``cargo xtask reproduce`` learns them, or read from ``cache_dir``
        (the reproduction's is ``results/socialnav/cache``) when they are
        there; learned ones are written there. Ctrl-C interrupts between
        iterates (nothing is cached). With ``with_info``, a third item: a
        dict of ``mismatch_d``, ``mismatch_f``, ``converged``,
        ``planner_calls_d``, ``planner_calls_f``, ``stop_d``, ``stop_f``,
        ``key``, ``cached``."""
        w_d, w_f, info = self._native.ground_truth(
            None if cache_dir is None else str(cache_dir))
        return (w_d, w_f, info) if with_info else (w_d, w_f)

    def __repr__(self) -> str:
        return (f"irlf.SocialNav({self.grid} x {self.grid} cells, h = {self.horizon}, "
                f"seed {self.seed}, {self.model!r})")


def socialnav(preset: str = "full", seed: int = 2016, grid: Optional[int] = None,
              ground_truth_iterations: Optional[int] = None,
              ground_truth_tolerance: Optional[float] = None) -> SocialNav:
    """Generates the social-navigation runs (47 in D, 59 in F) from
    ``seed`` and builds the domain: preset ``"full"`` (15 x 15 cells,
    810,000 states) or ``"quick"`` (9 x 9, 104,976 states), both with the
    ground truth to a max-norm gradient of 0.05; ``grid``,
    ``ground_truth_iterations`` (iterates at most per fit) and
    ``ground_truth_tolerance`` override the preset's. The GIL is released
    while it builds."""
    return SocialNav(_irlf.socialnav(
        str(preset), int(seed),
        None if grid is None else int(grid),
        None if ground_truth_iterations is None else int(ground_truth_iterations),
        None if ground_truth_tolerance is None else float(ground_truth_tolerance)))
