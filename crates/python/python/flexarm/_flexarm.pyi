"""Type stubs of the extension module ``flexarm._flexarm`` (the Rust crate flexarm-python).

The public API is the package ``flexarm`` (``flexarm/__init__.py``), which wraps these
functions; they take contiguous float64 NumPy arrays and return plain dicts, tuples and
arrays."""

from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

_F64 = npt.NDArray[np.float64]
_Terms = List[Tuple[_F64, float]]

class FlexarmError(Exception):
    """An error of flexarm: bad input (naming the argument and its allowed range), a scene
    file's error (file:line:col) or a failed computation."""

class Design:
    """A computed design and the plant it is analysed on."""

    def summary(self) -> Dict[str, Any]: ...
    def transfer(self, name: str) -> Tuple[_Terms, _Terms]: ...
    def margins(self) -> Dict[str, Any]: ...
    def stability(self) -> Dict[str, Any]: ...

def design(
    gain: float,
    delay_s: float,
    a: float,
    e: float,
    f: float,
    disturbance_freq_rad_s: float,
    modes: Optional[Sequence[Tuple[float, float, float, float]]],
    ignore_modes: bool,
    prefilter_tau_s: Optional[float],
    prefilter: bool,
    epsilon_s: float,
    plant_gain: Optional[float],
    plant_delay_s: Optional[float],
) -> Design: ...
def margins(num: _F64, den: _F64, delay_s: float) -> Dict[str, Any]: ...
def stable(num: _F64, den: _F64, delay_s: float) -> Dict[str, Any]: ...
def identify(
    t: _F64,
    torque: _F64,
    rate: _F64,
    modes: Optional[int],
    period_s: Optional[float] = None,
    harmonics: Optional[Sequence[int]] = None,
    transient_periods: int = 1,
    drive_hint_rad_s: Optional[float] = None,
) -> Dict[str, Any]: ...
def run_scene(
    path: str, backend: Optional[str], log_path: Optional[str] = None
) -> Tuple[str, List[Dict[str, Any]], Optional[Dict[str, Any]]]: ...
def read_log(path: str) -> Tuple[Dict[str, Dict[str, str]], Dict[str, Dict[str, _F64]]]: ...
