"""The bridge's stiffness following its temperature, for a simulated stream (a truth that drifts).

A deck's stiffness changes with its temperature: concrete and asphalt soften as they warm, and
bearings and joints stiffen when cold. Continuous monitoring of bridges shows natural frequencies that
move by several per cent over the seasons and measurably within a day (Peeters & De Roeck 2001, the
Z24 bridge: frequencies fall as the temperature rises above freezing). A weighing calibrated at one
temperature then weighs at another with a bias in proportion.

**The relation.** The deck's temperature follows the same daily cycle as the strain gauges' drift
(:class:`~core.wim.stream.SensorNoise`: period ``P = drift_period_s``, phase ``φ`` drawn from the noise
seed, common to all gauges), about its value at the calibration::

    ΔT(t) = offset_k + amplitude_k · (sin(2πt/P + φ) − sin φ)          (K; ΔT(0) = offset_k)
    E(t)  = E_true · (1 + stiffness_per_kelvin · ΔT(t))

``stiffness_per_kelvin`` is the relative change of Young's modulus (of EI for a beam) per kelvin,
negative when the deck softens as it warms; the frequencies then move by about half that share,
``f(t) = f_true · √(E(t)/E_true)``, and the static response by ``E_true/E(t)``. A uniform factor leaves
the mass-normalised mode shapes unchanged, so only the frequencies are scaled (:class:`TemperedModel`).

**How the stream uses it.** The factor is held constant over each simulated piece of the stream
(at most ``max_segment_s``, 8 s by default) and over each free vibration between clusters, taken
at the piece's start. A daily cycle of amplitude A changes the factor by at most
``|stiffness_per_kelvin| · A · 2π/P`` per second: 1.4·10⁻⁵ over 8 s for −0.3 %/K and 8 K, well
below what a weighing can see.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..bridge.base import ModalModel
from ..errors import CaseError

#: The factor's resolution between pieces: factors within it share one model (and its tables).
FACTOR_STEP = 1e-7


@dataclass(frozen=True)
class TemperatureSpec:
    """The deck's temperature history relative to its calibration, and its effect on stiffness.

    Parameters
    ----------
    stiffness_per_kelvin : float
        Relative change of the deck's stiffness per kelvin (1/K); 0: stiffness constant (the default).
    amplitude_k : float
        Half the daily swing of the deck's temperature (K).
    offset_k : float
        The deck's temperature at t = 0 minus its temperature at the calibration (K).
    """

    stiffness_per_kelvin: float = 0.0
    amplitude_k: float = 0.0
    offset_k: float = 0.0

    def __post_init__(self):
        for name, value in asdict(self).items():
            if not math.isfinite(value):
                raise CaseError(f"temperature.{name}", f"must be finite, got {value!r}")
        if self.amplitude_k < 0:
            raise CaseError("temperature.amplitude", f"must be ≥ 0 K, got {self.amplitude_k!r}")
        worst = abs(self.stiffness_per_kelvin) * (abs(self.offset_k) + 2.0 * self.amplitude_k)
        if worst > 0.5:
            raise CaseError("temperature.stiffness_per_kelvin",
                            f"changes the stiffness by up to {100 * worst:.3g} % over the cycle; at most 50 % is "
                            "accepted (|stiffness_per_kelvin| · (|offset| + 2 · amplitude) ≤ 0.5)")

    @property
    def is_constant(self) -> bool:
        return self.stiffness_per_kelvin == 0.0

    def temperature_k(self, t_s, period_s: float, phase_rad: float):
        """ΔT at times ``t_s`` (K, relative to the calibration)."""
        t = np.asarray(t_s, dtype=float)
        return self.offset_k + self.amplitude_k * (np.sin(2 * np.pi * t / period_s + phase_rad) - math.sin(phase_rad))

    def factor(self, t_s, period_s: float, phase_rad: float):
        """E(t)/E_true at times ``t_s``."""
        return 1.0 + self.stiffness_per_kelvin * self.temperature_k(t_s, period_s, phase_rad)


def temperature_phase(noise_seed: int) -> float:
    """The phase φ of the daily cycle, common to the gauges' drift and the deck's temperature."""
    common = np.random.default_rng(np.random.SeedSequence([noise_seed, 12]))
    return float(common.uniform(-np.pi / 3, np.pi / 3))


class TemperedModel(ModalModel):
    """A bridge's modes with its stiffness multiplied by ``factor``: frequencies × √factor, the same
    mass-normalised shapes (every shape method is the base model's own)."""

    def __init__(self, base: ModalModel, factor: float):
        if not (math.isfinite(factor) and factor > 0):
            raise ValueError(f"stiffness factor must be > 0, got {factor!r}")
        self.base = base
        self.factor = float(factor)
        self.frequencies_hz = np.asarray(base.frequencies_hz, dtype=float) * math.sqrt(self.factor)
        self.damping_ratios = np.asarray(base.damping_ratios, dtype=float)
        self.length_m = base.length_m
        self.width_m = base.width_m
        self.bottom_fibre_m = base.bottom_fibre_m

    def shapes(self, x, y, dx_order: int = 0) -> np.ndarray:
        return self.base.shapes(x, y, dx_order)

    def shapes_and_slopes(self, x, y, out=None):
        return self.base.shapes_and_slopes(x, y, out=out)

    def strains(self, x, y) -> np.ndarray:
        return self.base.strains(x, y)

    def strains_three_node(self, x, y, spacing_m: float) -> np.ndarray:
        return self.base.strains_three_node(x, y, spacing_m)

    def on_deck(self, x, y) -> np.ndarray:
        return self.base.on_deck(x, y)

    def gives_strain(self, strain_formula: str = "exact") -> bool:
        return self.base.gives_strain(strain_formula)

    def no_strain_reason(self) -> str:
        return self.base.no_strain_reason()

    @property
    def default_strain_spacing_m(self) -> float:
        return self.base.default_strain_spacing_m

    def modal_influence_field(self, weights: np.ndarray):
        return self.base.modal_influence_field(weights)

    @property
    def has_static_stiffness(self) -> bool:  # type: ignore[override]
        return self.base.has_static_stiffness

    def static_influence_field(self, xs: float, ys: float, response: str, strain_formula: str):
        """The base model's static field (solved once, from its cache) divided by the factor: the static
        response of a stiffer deck."""
        from ..responses.influence import static_field

        return _ScaledField(static_field(self.base, xs, ys, response, strain_formula), 1.0 / self.factor)

    def station_rows(self, x, y, kind: str = "deflection") -> np.ndarray:
        return self.base.station_rows(x, y, kind)

    def influence_cache_key(self):
        key = self.base.influence_cache_key()
        return None if key is None else ("tempered", key, self.factor)


class _ScaledField:
    """A static influence field times a constant, with the evaluators the field has (``grid``, and
    ``patch_average``: the plate's exact average over a tyre's contact patch)."""

    def __init__(self, field, scale: float):
        self.field, self.scale = field, scale
        if hasattr(field, "grid"):
            self.grid = lambda xg, yg: self.scale * self.field.grid(xg, yg)
        if hasattr(field, "patch_average"):
            self.patch_average = lambda x, y, a, b: self.scale * self.field.patch_average(x, y, a, b)

    def __call__(self, x, y):
        return self.scale * self.field(x, y)


class TemperedModels:
    """The stream's bridge at each piece's start: one :class:`TemperedModel` per factor (to
    :data:`FACTOR_STEP`), the base model itself while the factor is 1."""

    def __init__(self, base: ModalModel, spec: TemperatureSpec | None, period_s: float, phase_rad: float):
        self.base, self.spec, self.period_s, self.phase_rad = base, spec, period_s, phase_rad
        self._models: dict[int, ModalModel] = {}
        self.factors: list[float] = []

    def at(self, t_s: float) -> ModalModel:
        if self.spec is None or self.spec.is_constant:
            return self.base
        f = float(self.spec.factor(t_s, self.period_s, self.phase_rad))
        self.factors.append(f)
        key = int(round((f - 1.0) / FACTOR_STEP))
        if key == 0:
            return self.base
        model = self._models.get(key)
        if model is None:
            model = self._models[key] = TemperedModel(self.base, 1.0 + key * FACTOR_STEP)
        return model

    def summary(self) -> dict | None:
        """What the truth records: the relation's parameters and the range of factors used."""
        if self.spec is None or self.spec.is_constant:
            return None
        return {**asdict(self.spec), "period_s": self.period_s, "phase_rad": self.phase_rad,
                "factor_min": min(self.factors, default=1.0), "factor_max": max(self.factors, default=1.0)}
