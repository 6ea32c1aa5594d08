"""flexarm from Python: exact-delay margins and closed-loop verdicts of any rational loop
with a dead time, the paper's Smith-predictor design, identification of integrator +
flexible modes + delay, and scene runs of the flexible arm.

Every number is computed by the Rust crates of flexarm (the extension module
``flexarm._flexarm``); this package turns their results into NumPy arrays and small
classes. Units are SI and radians, and names carry them (``delay_s``, ``freq_rad_s``).

>>> import flexarm
>>> print(flexarm.design(20, 0.2, 1, 2, 2, 1.5).margins())  # doctest: +SKIP
Margins(GM 2.99 at 9.51 rad/s, PM 46.9° at 3.09 rad/s, DM 0.265 s, VM 0.626 at 6.33 rad/s; ...)
"""

from __future__ import annotations

import json as _json
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _flexarm
from ._flexarm import FlexarmError

__version__: str = _flexarm.__version__

__all__ = [
    "FlexarmError",
    "TransferFunction",
    "Margins",
    "GainCrossing",
    "PhaseCrossing",
    "Stability",
    "Design",
    "Identified",
    "Run",
    "SceneResult",
    "design",
    "margins",
    "stable",
    "identify",
    "run_scene",
    "read_log",
    "DEFAULT_EPSILON_S",
]

#: Default roll-off ε of the approximate inverse (s), as ``flexarm design``'s ``--epsilon``.
DEFAULT_EPSILON_S: float = 1e-4

_Terms = List[Tuple[np.ndarray, float]]


def _poly_eval(coeffs: np.ndarray, s: np.ndarray) -> np.ndarray:
    return np.polyval(coeffs, s)


class TransferFunction:
    """A transfer function with exact delays, ``Σ nᵢ(s) e^{-τᵢ s} / Σ dⱼ(s) e^{-θⱼ s}``.

    ``num_terms`` and ``den_terms`` are lists of ``(coefficients, delay_s)`` with the
    coefficients in descending powers (NumPy's ``polyval`` order). Most results are of the
    form ``num(s)/den(s) · e^{-delay_s s}``: for them ``num``, ``den`` and ``delay_s`` give the
    rational part and the delay, and :meth:`to_control` the python-control model.
    """

    def __init__(self, num_terms: _Terms, den_terms: _Terms) -> None:
        self.num_terms: _Terms = [(np.asarray(c, dtype=float), float(t)) for c, t in num_terms]
        self.den_terms: _Terms = [(np.asarray(c, dtype=float), float(t)) for c, t in den_terms]

    @property
    def is_rational_with_delay(self) -> bool:
        """Whether it is ``num(s)/den(s) · e^{-delay_s s}`` (one term above and below)."""
        return len(self.num_terms) == 1 and len(self.den_terms) == 1

    def _single(self) -> Tuple[np.ndarray, np.ndarray, float]:
        if not self.is_rational_with_delay:
            raise FlexarmError(
                f"this transfer function has {len(self.num_terms)} numerator and "
                f"{len(self.den_terms)} denominator delay terms; it is not num/den · e^(-Ts) "
                "(use num_terms/den_terms, or evaluate it with freq_response)"
            )
        (n, tn), (d, td) = self.num_terms[0], self.den_terms[0]
        return n, d, tn - td

    @property
    def num(self) -> np.ndarray:
        """Numerator coefficients of the rational part (descending powers)."""
        return self._single()[0]

    @property
    def den(self) -> np.ndarray:
        """Denominator coefficients of the rational part (descending powers)."""
        return self._single()[1]

    @property
    def delay_s(self) -> float:
        """The delay (s) of ``num/den · e^{-delay_s s}``."""
        return self._single()[2]

    def __call__(self, s: Union[complex, np.ndarray]) -> np.ndarray:
        """The exact value at complex ``s`` (delays as ``e^{-τs}``, no Padé)."""
        s = np.asarray(s, dtype=complex)
        num = sum(_poly_eval(c, s) * np.exp(-t * s) for c, t in self.num_terms)
        den = sum(_poly_eval(c, s) * np.exp(-t * s) for c, t in self.den_terms)
        return num / den

    def freq_response(self, freq_rad_s: Union[float, np.ndarray]) -> np.ndarray:
        """``G(jω)`` at ``freq_rad_s`` (rad/s), exact."""
        return self(1j * np.asarray(freq_rad_s, dtype=float))

    def to_control(self) -> Tuple[Any, float]:
        """``(control.TransferFunction(num, den), delay_s)``: python-control's model of the
        rational part and the delay it leaves out (python-control itself can only
        approximate it, e.g. ``control.pade(delay_s, n)``). Needs python-control."""
        try:
            import control  # type: ignore[import-not-found]
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError(
                "to_control() needs python-control: pip install control"
            ) from e
        n, d, delay_s = self._single()
        return control.TransferFunction(n, d), delay_s

    def margins(self) -> "Margins":
        """Margins of this loop with its exact delay (see :func:`margins`)."""
        n, d, delay_s = self._single()
        return margins(n, d, delay_s)

    def __repr__(self) -> str:
        if self.is_rational_with_delay:
            n, d, t = self._single()
            return f"TransferFunction(num={n.tolist()}, den={d.tolist()}, delay_s={t})"
        return (
            f"TransferFunction({len(self.num_terms)} numerator terms, "
            f"{len(self.den_terms)} denominator terms, exact delays)"
        )


@dataclass(frozen=True)
class GainCrossing:
    """A gain crossing ``|G(jω)| = 1``: its frequency, phase margin and delay margin."""

    freq_rad_s: float
    phase_margin_deg: float
    delay_margin_s: float


@dataclass(frozen=True)
class PhaseCrossing:
    """A phase crossing ``∠G(jω) = −180°``: its frequency and gain margin ``1/|G|``."""

    freq_rad_s: float
    gain_margin: float


def _fmt(x: Optional[float], unit: str = "", spec: str = ".3g") -> str:
    return "—" if x is None or not np.isfinite(x) else f"{x:{spec}}{unit}"


@dataclass(frozen=True)
class Margins:
    """Gain, phase, delay and vector margins with the exact delay, and every crossing.

    ``gm`` is the gain margin with the smallest ``|ln GM|`` (``None`` without a phase
    crossing), ``pm_deg`` the phase margin smallest in magnitude, ``dm_s`` the smallest delay
    margin over the gain crossings, ``vm`` the vector margin ``min_ω |1 + G(jω)|``.
    """

    gm: Optional[float]
    gm_db: Optional[float]
    gm_freq_rad_s: Optional[float]
    pm_deg: Optional[float]
    pm_freq_rad_s: Optional[float]
    dm_s: Optional[float]
    dm_freq_rad_s: Optional[float]
    vm: float
    vm_freq_rad_s: float
    gain_crossings: Tuple[GainCrossing, ...] = field(default_factory=tuple)
    phase_crossings: Tuple[PhaseCrossing, ...] = field(default_factory=tuple)

    @classmethod
    def _from_dict(cls, d: Dict[str, Any]) -> "Margins":
        g = tuple(GainCrossing(*c) for c in d.pop("gain_crossings"))
        p = tuple(PhaseCrossing(*c) for c in d.pop("phase_crossings"))
        return cls(gain_crossings=g, phase_crossings=p, **d)

    def __str__(self) -> str:
        """The summary at the paper's precision (3 significant digits, PM to 0.1°); the
        attributes hold the full values."""
        return (
            f"Margins(GM {_fmt(self.gm)} at {_fmt(self.gm_freq_rad_s, ' rad/s')}, "
            f"PM {_fmt(self.pm_deg, '°', '.1f')} at {_fmt(self.pm_freq_rad_s, ' rad/s')}, "
            f"DM {_fmt(self.dm_s, ' s')}, VM {_fmt(self.vm)} at "
            f"{_fmt(self.vm_freq_rad_s, ' rad/s')}; {len(self.gain_crossings)} gain and "
            f"{len(self.phase_crossings)} phase crossings)"
        )


@dataclass(frozen=True)
class Stability:
    """The closed-loop verdict of ``1 + G = 0`` with the exact delay: the number of poles in
    the open right half-plane (an argument-principle count on the quasi-polynomial, no Padé).
    Truthy when stable."""

    stable: bool
    unstable_poles: int
    degree: int
    swept_to_rad_s: float
    evaluations: int

    def __bool__(self) -> bool:
        return self.stable

    def __str__(self) -> str:
        word = "stable" if self.stable else "unstable"
        return (
            f"Stability({word}: {self.unstable_poles} closed-loop poles in the right "
            f"half-plane; characteristic degree {self.degree})"
        )

    __repr__ = __str__


def _array(x: Any, name: str) -> np.ndarray:
    a = np.ascontiguousarray(np.asarray(x, dtype=float).ravel())
    if a.ndim != 1:
        raise FlexarmError(f"{name}: must be one-dimensional")
    return a


def margins(num: Sequence[float], den: Sequence[float], delay_s: float = 0.0) -> Margins:
    """Margins of the loop ``G(s) = num(s)/den(s) · e^{-delay_s s}`` with the exact delay.

    ``num`` and ``den`` are coefficients in descending powers (python-control's and NumPy's
    order); the loop must be proper. Returns GM, PM, DM and VM with every gain and phase
    crossing. Raises :class:`FlexarmError` for bad input."""
    return Margins._from_dict(
        _flexarm.margins(_array(num, "num"), _array(den, "den"), float(delay_s))
    )


def stable(num: Sequence[float], den: Sequence[float], delay_s: float = 0.0) -> Stability:
    """The closed-loop verdict of unit negative feedback around
    ``num(s)/den(s) · e^{-delay_s s}`` (exact delay): a :class:`Stability`, truthy when the
    closed loop is stable."""
    return Stability(**_flexarm.stable(_array(num, "num"), _array(den, "den"), float(delay_s)))


class Design:
    """The paper's design: ``Q(s) = (bs² + cs + d)/(s² + es + f)``, ``C0``, the feedback
    controller ``C1`` (with the predictor's exact delay), ``T0`` and the prefilter ``H``,
    analysed on the plant ``K/s · R0(s) · e^{-Td s}``."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner
        s = inner.summary()
        self.params: Dict[str, Any] = s
        #: Numerator coefficients of Q (s², s¹, s⁰).
        self.b: float = s["b"]
        self.c: float = s["c"]
        self.d: float = s["d"]
        #: Time constant τ of H = 1/(1 + τs) (s), ``None`` for H = 1.
        self.prefilter_tau_s: Optional[float] = s["prefilter_tau_s"]
        self.epsilon_s: float = s["epsilon_s"]

    def _tf(self, name: str) -> TransferFunction:
        num, den = self._inner.transfer(name)
        return TransferFunction(num, den)

    @property
    def q(self) -> TransferFunction:
        """``Q(s)`` of eq. (12)."""
        return self._tf("q")

    @property
    def c0(self) -> TransferFunction:
        """``C0(s)`` of eq. (13)."""
        return self._tf("c0")

    @property
    def c1(self) -> TransferFunction:
        """The feedback controller ``C1(s)`` (the predictor's delay inside: several terms)."""
        return self._tf("c1")

    @property
    def t0(self) -> TransferFunction:
        """The nominal set-point response ``T0(s) = N_T/((s²+es+f)(s+a)²) · e^{-T̂d s}``."""
        return self._tf("t0")

    @property
    def h(self) -> TransferFunction:
        """The prefilter ``H(s)``."""
        return self._tf("h")

    @property
    def r_eps_inv(self) -> TransferFunction:
        """The approximate inverse ``R̂ε⁻¹(s)`` of the flexible part."""
        return self._tf("r_eps_inv")

    @property
    def plant(self) -> TransferFunction:
        """The analysed plant ``K/s · R0(s) · e^{-Td s}``."""
        return self._tf("plant")

    @property
    def loop(self) -> TransferFunction:
        """The analysed open loop ``plant · C1``."""
        return self._tf("loop")

    def margins(self) -> Margins:
        """GM, PM, DM, VM (every crossing) of ``plant · C1``, exact delay, adaptive grid."""
        return Margins._from_dict(self._inner.margins())

    def stability(self) -> Stability:
        """The closed-loop verdict of ``plant · C1`` (exact delay)."""
        return Stability(**self._inner.stability())

    def __repr__(self) -> str:
        return (
            f"Design(b={self.b:.6g}, c={self.c:.6g}, d={self.d:.6g}, "
            f"prefilter_tau_s={self.prefilter_tau_s}, epsilon_s={self.epsilon_s})"
        )


_Mode = Tuple[float, float, float, float]


def design(
    gain: float,
    delay_s: float,
    a: float,
    e: float,
    f: float,
    disturbance_freq_rad_s: float,
    modes: Union[None, str, Sequence[_Mode]] = None,
    prefilter_tau_s: Optional[float] = None,
    *,
    prefilter: bool = True,
    epsilon_s: float = DEFAULT_EPSILON_S,
    plant_gain: Optional[float] = None,
    plant_delay_s: Optional[float] = None,
) -> Design:
    """The paper's design for the model ``K̂/s · R̂0 · e^{-T̂d s}`` (``gain`` = K̂,
    ``delay_s`` = T̂d), as ``flexarm design --gain … --delay … --a … --e … --f …
    --disturbance-frequency …`` computes it.

    ``modes``: ``None`` (the paper's drive pair and flexible mode), ``"none"`` (ignore the
    flexible part in the controller, R̂ε = 1, like ``--ignore-flexible-modes``), or a list of
    ``(antiresonance_rad_s, antiresonance_damping, resonance_rad_s, resonance_damping)`` with
    the paper's drive pair. ``prefilter_tau_s``: τ of ``H = 1/(1 + τs)`` (s); ``None`` picks
    it automatically; ``prefilter=False`` gives ``H = 1``. The analysed plant has gain
    ``plant_gain`` and delay ``plant_delay_s`` (default K̂ and T̂d) and the same ``R0``.
    """
    ignore = False
    mode_list: Optional[List[_Mode]] = None
    if isinstance(modes, str):
        if modes == "none":
            ignore = True
        elif modes != "paper":
            raise FlexarmError(f'modes = {modes!r}: must be None, "paper", "none" or a list')
    elif modes is not None:
        mode_list = [tuple(float(v) for v in m) for m in modes]  # type: ignore[misc]
        if any(len(m) != 4 for m in mode_list):
            raise FlexarmError(
                "modes: each mode is (antiresonance_rad_s, antiresonance_damping, "
                "resonance_rad_s, resonance_damping)"
            )
    inner = _flexarm.design(
        float(gain), float(delay_s), float(a), float(e), float(f),
        float(disturbance_freq_rad_s), mode_list, ignore,
        None if prefilter_tau_s is None else float(prefilter_tau_s), bool(prefilter),
        float(epsilon_s),
        None if plant_gain is None else float(plant_gain),
        None if plant_delay_s is None else float(plant_delay_s),
    )
    return Design(inner)


@dataclass(frozen=True)
class Identified:
    """An identified model ``K/s · R0(s) · e^{-Td s}`` with the standard error σ of every
    parameter (from the fit's Jacobian, scaled by the reduced χ²)."""

    gain: float
    delay_s: float
    #: Drive pole pair ``(freq_rad_s, damping)``.
    motor: Tuple[float, float]
    #: Flexible modes ``(antiresonance_rad_s, antiresonance_damping, resonance_rad_s,
    #: resonance_damping)``.
    modes: Tuple[_Mode, ...]
    #: Parameter name → identified value.
    values: Dict[str, float]
    #: Parameter name → σ.
    sigma: Dict[str, float]
    quality: Dict[str, float]
    order_rule: str
    warnings: Tuple[str, ...]
    dt_s: float
    period_samples: int
    #: The identified plant ``K/s · R0(s) · e^{-Td s}`` (``to_control()`` for python-control).
    transfer_function: TransferFunction

    def design(self, a: float = 1.0, e: float = 2.0, f: float = 2.0,
               disturbance_freq_rad_s: float = 1.5, **kwargs: Any) -> Design:
        """The paper's design on this model (gain, delay and modes)."""
        return design(self.gain, self.delay_s, a, e, f, disturbance_freq_rad_s,
                      modes=list(self.modes) if self.modes else "none", **kwargs)

    def __str__(self) -> str:
        rows = ", ".join(
            f"{k} = {v:.6g} ± {self.sigma[k]:.2g}" for k, v in self.values.items()
        )
        return f"Identified({len(self.modes)} modes, {self.order_rule}: {rows})"

    __repr__ = __str__


def identify(
    t: Sequence[float],
    torque: Sequence[float],
    rate: Sequence[float],
    modes: Union[str, int] = "auto",
    *,
    period_s: Optional[float] = None,
    harmonics: Optional[Sequence[int]] = None,
    transient_periods: int = 1,
    drive_hint_rad_s: Optional[float] = None,
) -> Identified:
    """Identifies ``K/s · R0(s) · e^{-Td s}`` from a periodic (multisine) experiment: uniformly
    sampled times ``t`` (s), the torque command (N·m) and the measured hub rate (rad/s).

    The period is the torque's shortest exact repetition unless ``period_s`` is given, the
    excited lines its non-zero DFT lines unless ``harmonics`` is given; the first
    ``transient_periods`` periods are dropped. ``modes``: ``"auto"`` (the order chosen from the
    data, at most 4 modes) or a fixed number of flexible modes."""
    if isinstance(modes, str):
        if modes != "auto":
            raise FlexarmError(f'modes = {modes!r}: must be "auto" or a number of modes >= 0')
        n_modes: Optional[int] = None
    else:
        if int(modes) != modes or modes < 0:
            raise FlexarmError(f'modes = {modes!r}: must be "auto" or a number of modes >= 0')
        n_modes = int(modes)
    if int(transient_periods) != transient_periods or transient_periods < 0:
        raise FlexarmError(f"transient_periods = {transient_periods!r}: must be an integer >= 0")
    r = _flexarm.identify(
        _array(t, "t"), _array(torque, "torque"), _array(rate, "rate"), n_modes,
        None if period_s is None else float(period_s),
        None if harmonics is None else [int(h) for h in harmonics],
        int(transient_periods),
        None if drive_hint_rad_s is None else float(drive_hint_rad_s),
    )
    values = {name: v for name, v, _ in r["estimates"]}
    sigma = {name: s for name, _, s in r["estimates"]}
    return Identified(
        gain=r["gain"], delay_s=r["delay_s"], motor=tuple(r["motor"]),
        modes=tuple(tuple(m) for m in r["modes"]), values=values, sigma=sigma,
        quality=r["quality"], order_rule=r["order_rule"], warnings=tuple(r["warnings"]),
        dt_s=r["dt_s"], period_samples=r["period_samples"],
        transfer_function=TransferFunction(*r["transfer"]),
    )


def _ns(v: Any) -> Any:
    """JSON → attribute access (``SimpleNamespace``), lists kept as lists."""
    if isinstance(v, dict):
        return SimpleNamespace(**{k: _ns(x) for k, x in v.items()})
    if isinstance(v, list):
        return [_ns(x) for x in v]
    return v


@dataclass
class Run:
    """One (controller, case) run: its signals as NumPy arrays and its metrics."""

    controller: str
    case: str
    #: Sample times (s).
    t_s: np.ndarray
    #: Reference (rad/s) and the prefiltered reference.
    reference: np.ndarray
    reference_filtered: np.ndarray
    #: Hub rate (rad/s) and controller torque (N·m), disturbance (N·m).
    output: np.ndarray
    control: np.ndarray
    disturbance: np.ndarray
    #: Every logged column by name (``t``/``t_s``, ``r``, ``y``, ``u``, ``d``, ``c_…``).
    signals: Dict[str, np.ndarray]
    #: The run's object of ``flexarm run --json`` (metrics, stability, …), attribute access.
    metrics: Any
    json: Dict[str, Any]


@dataclass
class SceneResult:
    """The result of a scene: identification, designs (margins, verdicts), runs and
    expectations, as ``flexarm run --json`` prints them (``json``), with attribute access
    (``identification``, ``designs``, ``expectations``) and the runs' signals as NumPy
    arrays."""

    json: Dict[str, Any]
    backend: str
    identification: Any
    designs: List[Any]
    runs: List[Run]
    expectations: List[Any]
    #: The identification experiment's record (``t_s``, ``torque_nm``, ``rate_rad_s``,
    #: ``period_samples``, ``transient_periods``, ``harmonics``), when the scene ran one.
    ident_record: Optional[Dict[str, Any]] = None

    @property
    def all_ok(self) -> bool:
        """Whether every expectation holds."""
        return all(e["ok"] for e in self.json["expectations"])

    def run(self, controller: str, case: str) -> Run:
        """The run of ``controller`` on ``case``."""
        for r in self.runs:
            if r.controller == controller and r.case == case:
                return r
        raise FlexarmError(f"no run of controller {controller!r} on case {case!r}")


def _result(j: Dict[str, Any], runs: List[Run], record: Optional[Dict[str, Any]]) -> SceneResult:
    return SceneResult(
        json=j, backend=j.get("backend", ""), identification=_ns(j.get("identification")),
        designs=_ns(j.get("designs", [])), runs=runs,
        expectations=_ns(j.get("expectations", [])), ident_record=record,
    )


def _run(controller: str, case: str, sig: Dict[str, np.ndarray], j: Dict[str, Any]) -> Run:
    t = sig.get("t_s", sig.get("t"))
    return Run(
        controller=controller, case=case, t_s=t, reference=sig["r"],
        reference_filtered=sig.get("r_filtered", sig["r"]), output=sig["y"],
        control=sig["u"], disturbance=sig["d"], signals=sig, metrics=_ns(j), json=j,
    )


def run_scene(path: Any, backend: Optional[str] = "linear", *, log_path: Any = None) -> SceneResult:
    """Runs a scene file (identify → design → closed loops → metrics → expectations), as
    ``flexarm run --json --backend BACKEND`` does, keeping every sample.

    ``backend``: ``"linear"`` (the exact linear twin), ``"rapier"`` (the multibody arm) or
    ``None`` (the scene's ``sim.backend``). ``log_path``: also write the run's MCAP log
    there. The GIL is released while the scene runs. Scene errors raise
    :class:`FlexarmError` with ``file:line:col``."""
    text, runs, record = _flexarm.run_scene(
        str(path), backend, None if log_path is None else str(log_path)
    )
    j = _json.loads(text)
    run_objs = [
        _run(r["controller"], r["case"], r["signals"], rj)
        for r, rj in zip(runs, j["runs"])
    ]
    return _result(j, run_objs, record)


def _unflatten(flat: Dict[str, str]) -> Any:
    """The flat ``a.b[0].c`` → text maps of the log's metadata back to nested JSON values."""
    root: Dict[str, Any] = {}
    for key, text in flat.items():
        try:
            value: Any = _json.loads(text)
        except ValueError:
            value = text
        parts: List[Union[str, int]] = []
        for dotted in key.split("."):
            name, *idx = dotted.split("[")
            if name:
                parts.append(name)
            parts.extend(int(i.rstrip("]")) for i in idx)
        node: Any = root
        for here, nxt in zip(parts, parts[1:]):
            empty: Any = [] if isinstance(nxt, int) else {}
            if isinstance(here, int):
                while len(node) <= here:
                    node.append(None)
                if node[here] is None:
                    node[here] = empty
                node = node[here]
            else:
                node = node.setdefault(here, empty)
        last = parts[-1]
        if isinstance(last, int):
            while len(node) <= last:
                node.append(None)
            node[last] = value
        else:
            node[last] = value
    return root


def read_log(path: Any) -> SceneResult:
    """Reads an MCAP log written by ``flexarm run`` / ``flexarm report`` (or
    ``run_scene(..., log_path=…)``): the identification, designs, every run's metrics and the
    expectations from its metadata, and the loop signals of ``/loop/<controller>/<case>``
    (at the log's signal rate) as NumPy arrays."""
    meta, topics = _flexarm.read_log(str(path))
    scene = meta.get("scene", {})
    j: Dict[str, Any] = {
        "scene": scene.get("path"),
        "backend": scene.get("backend"),
        "identification": _unflatten(meta.get("identification", {})),
        "designs": [_unflatten(v) for k, v in meta.items() if k.startswith("design/")],
        "runs": [],
        "expectations": [
            _json.loads(v) for _, v in sorted(meta.get("expectations", {}).items())
        ],
        "interrupted": scene.get("interrupted") == "true",
        "mcap": str(path),
    }
    runs: List[Run] = []
    for k, v in meta.items():
        if not k.startswith("metrics/"):
            continue
        rj = _unflatten(v)
        j["runs"].append(rj)
        controller, case = rj.get("controller"), rj.get("case")
        sig = topics.get(f"/loop/{controller}/{case}")
        if sig is None:
            raise FlexarmError(f"{path}: no /loop/{controller}/{case} signals in the log")
        runs.append(_run(controller, case, sig, rj))
    return _result(j, runs, None)
