"""Type stubs of supertwist's native module (the package `supertwist` wraps it)."""

from typing import Any, Dict, List, Optional, Tuple

__version__: str

class ScenarioError(ValueError):
    """A scenario or an argument that cannot run: the command line's one line."""

class RefusedSample(ValueError):
    """A sample a controller or estimator refused (a non-finite input, or an update that
    diverges); the state is unchanged."""

def dict_to_toml(json: str) -> str: ...
def run(
    scenario: str,
    toml: bool,
    sets: List[str],
    trajectories: bool,
    sensitivity: bool,
    threads: int,
    progress: bool,
    out: Optional[str],
    force: bool,
    precision: Optional[str],
) -> Dict[str, Any]: ...
def study(
    scenario: str,
    toml: bool,
    sets: List[str],
    runs: Optional[int],
    seed: Optional[int],
    vertices: bool,
    threads: int,
    progress: bool,
) -> Dict[str, Any]: ...
def tune(
    scenario: str, toml: bool, sets: List[str], budget: Optional[int], seed: Optional[int], threads: int, progress: bool
) -> Dict[str, Any]: ...
def compare(
    scenario: str,
    toml: bool,
    sets: List[str],
    budget: Optional[int],
    seed: Optional[int],
    runs: Optional[int],
    threads: int,
    progress: bool,
) -> Dict[str, Any]: ...
def verify(quick: bool, threads: int) -> List[Dict[str, Any]]: ...
def scenarios() -> List[Tuple[str, str]]: ...

class Controller:
    def __init__(self, scenario: str) -> None: ...
    def step(
        self, r: float, theta: float, theta_dot: float, phi: float, r_dot: float = 0.0, r_ddot: float = 0.0
    ) -> float: ...
    def peek(
        self, r: float, theta: float, theta_dot: float, phi: float, r_dot: float = 0.0, r_ddot: float = 0.0
    ) -> float: ...
    def reset(self) -> None: ...
    @property
    def output(self) -> Dict[str, float]: ...
    @property
    def v(self) -> float: ...
    @property
    def network(self) -> Optional[Dict[str, Any]]: ...
    @property
    def ts(self) -> float: ...
    @property
    def kind(self) -> str: ...

class Estimator:
    def __init__(self, kind: str, parameter: float, ts: float) -> None: ...
    def update(self, y: float) -> float: ...
    def reset(self) -> None: ...
