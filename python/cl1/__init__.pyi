"""Type stubs of cl1 (the extension module cl1._cl1, re-exported here)."""

from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

from . import distributed as distributed
from . import plugins as plugins

__version__: str

_Path = Union[str, PathLike]
_Array = npt.ArrayLike

class BadInput(ValueError):
    """Bad input: what the `cl1` command line exits 2 on (a malformed world file, data file
    or argument), with the command line's one-line message."""

class Cl1Error(RuntimeError):
    """A failure of the computation itself (a diverged simulation, a non-finite result, an
    SDP that did not solve), with the command line's one-line message."""

def check(path: _Path, trust_plugins: bool = False) -> Dict[str, Any]:
    """`cl1 check PATH` as a dict (`valid` False when untrusted plugins were left unopened)."""

class World:
    """A checked world file, ready to check, run, certify or plan."""

    @staticmethod
    def load(path: _Path, trust_plugins: bool = False) -> "World": ...
    @staticmethod
    def from_toml(text: str, path: _Path = "<string>", trust_plugins: bool = False) -> "World": ...
    @property
    def name(self) -> str: ...
    @property
    def path(self) -> "PathLike[str]": ...
    @property
    def seed(self) -> int: ...
    def check(self) -> Dict[str, Any]:
        """What `cl1 check` reports: name, system, dimensions, sections, commands, summary."""
    def run(
        self,
        runs: Optional[int] = None,
        seed: Optional[int] = None,
        modes: Optional[Sequence[str]] = None,
        jobs: Optional[int] = None,
        traces: Optional[str] = None,
    ) -> "Results":
        """`cl1 run --runs RUNS --seed SEED --modes MODES --jobs JOBS` without writing files."""
    def write_plan(
        self,
        runs: Optional[int] = None,
        seed: Optional[int] = None,
        modes: Optional[Sequence[str]] = None,
    ) -> str:
        """Certify and plan once (`cl1 run --write-plan`): the plan.json text shards track."""
    def run_shard(
        self,
        shard: Tuple[int, int],
        plan: Optional[str] = None,
        runs: Optional[int] = None,
        seed: Optional[int] = None,
        modes: Optional[Sequence[str]] = None,
        jobs: Optional[int] = None,
        traces: Optional[str] = None,
    ) -> Tuple[str, str]:
        """Shard (k, n) of a split (`cl1 run --shard K/N`): (plan, partial) JSON texts."""
    def merge(self, plan: str, partials: Sequence[str]) -> Results:
        """The shards of one split merged (`cl1 merge`): the Results of a single run."""
    def certify(
        self,
        epsilon: Optional[float] = None,
        rho_a: Optional[float] = None,
        suprema: Optional[str] = None,
    ) -> Dict[str, Any]:
        """The `certificate.json` of `cl1 certify` as a dict.

        A certificate's `rigorous` means every constant of the argument for the loop named in
        `covers` is proven (`"sampled_data"`: the loop as it runs, for the piecewise-constant
        law); `uncounted` names the steps not yet proven and `probability` says that 1 − δ is
        over the GP model of h (Assumption 4).
        """
    def plan(self, rho: Optional[float] = None, data_size: Optional[int] = None) -> Dict[str, Any]:
        """`cl1 plan`: status, solved, times (K,), states (K, n), inputs (K, m), positions
        (K, 2), state_names, input_names, rho, planner, summary (plan.json)."""

class Results:
    """What `World.run` and `World.merge` return."""

    @property
    def certified_runs_safe(self) -> bool: ...
    @property
    def state_names(self) -> List[str]: ...
    @property
    def timings(self) -> List[Tuple[str, float]]: ...
    def to_dict(self) -> Dict[str, Any]:
        """results.json as `cl1 run` writes it."""
    def to_json(self) -> str:
        """results.json as text, byte for byte."""
    def runs(self) -> List[Dict[str, Any]]:
        """One dict per run: mode, mode_name, data_size, rho, certified and the run's fields."""
    def modes(self) -> List[Dict[str, Any]]:
        """One dict per mode: the table `cl1 run` prints."""
    def plans(self) -> Dict[str, Dict[str, Any]]:
        """Per mode label: status, times, states, inputs, positions."""
    def traces(self) -> List[Dict[str, Any]]:
        """The kept traces: mode, index, times, states, inputs, positions, errors, bound, energy."""

class GaussianProcess:
    """One exact GP per output column, with scikit-learn-like fit/predict."""

    def __init__(
        self,
        kernel: str = "squared_exponential",
        signal_std: float = 1.0,
        lengthscales: Optional[Sequence[float]] = None,
        noise_std: float = 0.01,
    ) -> None: ...
    def fit(self, x: _Array, y: _Array, optimize: bool = True, restarts: int = 3, seed: int = 0) -> "GaussianProcess": ...
    @overload
    def predict(self, x: _Array) -> np.ndarray: ...
    @overload
    def predict(self, x: _Array, return_std: bool, return_grad: bool = False) -> Any: ...
    def uniform_bound(
        self,
        box: _Array,
        delta: float = 0.01,
        lipschitz: Optional[float] = None,
        method: str = "grid",
        points: Optional[int] = None,
        seed: int = 0,
    ) -> Dict[str, Any]:
        """Theorem 3's bound over `box` ((d, 2) pairs), the `B.json` of `cl1 learn --bound`.

        `method`: `grid` (rigorous suprema), `branch_and_bound` (rigorous, within 1 %),
        `sampled` (not rigorous) or `prior` (rigorous, data-free). The probability 1 − `delta`
        is under the GP model with known hyperparameters (Assumption 4); after
        `fit(optimize=True)` they came from the same data, which Theorem 3 does not cover, and
        the dict says `hyperparameters_from_same_data: True`.
        """
    @property
    def hyperparameters_(self) -> List[Dict[str, Any]]: ...
    @property
    def log_marginal_likelihood_(self) -> Union[float, List[float]]: ...

class Metric:
    """A control contraction metric W(x)."""

    @staticmethod
    def synthesize(
        system: Union[str, World],
        lambda_: Optional[float] = None,
        epsilon: Optional[float] = None,
        samples: Optional[int] = None,
        condition_cap: Optional[float] = None,
    ) -> "Metric": ...
    @staticmethod
    def load(path: _Path) -> "Metric": ...
    def save(self, path: _Path) -> None: ...
    def eval(self, states: _Array) -> Tuple[np.ndarray, np.ndarray]:
        """(W, dW): (M, n, n) and (M, n, n, n) with dW[s, k] = ∂W/∂x_k."""
    def verify(self, samples: Optional[int] = None, random: int = 2000, time_budget: float = 600.0) -> Dict[str, Any]: ...
    @property
    def system_name(self) -> str: ...
    @property
    def state_dim(self) -> int: ...
    @property
    def contraction_rate(self) -> float: ...
    @property
    def w_bounds(self) -> Tuple[float, float]: ...
    @property
    def alpha_lower(self) -> float: ...
    @property
    def alpha_upper(self) -> float: ...
    @property
    def synthesis(self) -> Optional[Dict[str, Any]]: ...
