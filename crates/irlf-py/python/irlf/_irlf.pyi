"""Type stubs of the native module irlf._irlf (see irlf/__init__.py for the public API)."""

from typing import Any, Callable, Dict, Optional, Tuple

import numpy as np
import numpy.typing as npt

class Error(ValueError): ...
class ModelError(Error): ...
class ConfigError(Error): ...

class Policy:
    @property
    def probs(self) -> npt.NDArray[np.float64]: ...
    @property
    def values(self) -> npt.NDArray[np.float64]: ...
    @property
    def horizon(self) -> int: ...
    @property
    def stationary(self) -> bool: ...
    @property
    def discount(self) -> float: ...

class Model:
    def __init__(
        self,
        n_states: int,
        n_actions: int,
        indptr: npt.NDArray[np.int64],
        indices: npt.NDArray[np.int64],
        data: npt.NDArray[np.float64],
        features_dense: Optional[npt.NDArray[np.float64]] = None,
        features_csr: Optional[
            Tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]]
        ] = None,
        n_features: int = 0,
    ) -> None: ...
    @property
    def n_states(self) -> int: ...
    @property
    def n_actions(self) -> int: ...
    @property
    def n_features(self) -> int: ...
    @property
    def support(self) -> str: ...
    @property
    def nnz(self) -> int: ...
    @property
    def nnz_equivalent(self) -> int: ...
    @property
    def kind(self) -> str: ...
    def transition_csr(
        self,
    ) -> Tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]]: ...
    def features_csr(
        self,
    ) -> Tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]]: ...
    def plan(
        self, weights: npt.NDArray[np.float64], horizon: int, discount: float, stationary: bool
    ) -> Policy: ...
    def feature_expectations(
        self, policy: Policy, starts: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]: ...
    def visitation(
        self, policy: Policy, starts: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]: ...
    def release_memory(self) -> None: ...
    @property
    def spare_bytes(self) -> int: ...

class Demonstrations:
    @staticmethod
    def from_expectations(
        model: Model, feature_expectations: npt.NDArray[np.float64], start: npt.NDArray[np.float64]
    ) -> Demonstrations: ...
    @staticmethod
    def from_trajectories(
        model: Model,
        states: npt.NDArray[np.int64],
        actions: npt.NDArray[np.int64],
        discount: float,
    ) -> Demonstrations: ...
    @property
    def feature_expectations(self) -> npt.NDArray[np.float64]: ...
    @property
    def start(self) -> npt.NDArray[np.float64]: ...
    @property
    def n_trajectories(self) -> int: ...

def fit(
    model: Model,
    demos: Demonstrations,
    failures: Optional[Demonstrations],
    horizon: int,
    learning_rate: float,
    max_iter: int,
    tol: float,
    dual_tol: float,
    max_planner_calls: Optional[int],
    optimizer: str,
    adam: Tuple[float, float, float, float],
    lam: Tuple[float, float, float],
    discount: float,
    callback: Optional[Callable[[Dict[str, Any]], Optional[bool]]],
) -> Dict[str, Any]: ...
def builtin(
    name: str, scenario: Optional[str] = None
) -> Tuple[Model, npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

class SocialNav:
    @property
    def model(self) -> Model: ...
    @property
    def horizon(self) -> int: ...
    @property
    def grid(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def learning_rate(self) -> float: ...
    @property
    def ground_truth_iterations(self) -> int: ...
    def runs_d(self) -> Tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]: ...
    def runs_f(self) -> Tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]: ...
    def ground_truth(
        self, cache_dir: Optional[str] = None
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], Dict[str, Any]]: ...

def socialnav(
    preset: str = "full",
    seed: int = 2016,
    grid: Optional[int] = None,
    ground_truth_iterations: Optional[int] = None,
) -> SocialNav: ...
