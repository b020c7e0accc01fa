"""A wrist force/torque sensor model: what a real 6-axis F/T sensor adds to MuJoCo's exact wrench.

MuJoCo's ``force``/``torque`` sensors read the exact interaction wrench at the sensor site every
physics step. The environment averages them over each control period (as a sensor's low-pass
filter would) and tares them at reset; this model then adds white noise, a slowly drifting bias
(a random walk per control step) and saturation at the sensor's range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SensorModel:
    """Noise, drift and range of the F/T sensor (forces in N, torques in N m)."""

    force_noise: float = 0.05
    torque_noise: float = 0.002
    force_drift: float = 0.002  # bias random-walk step per control period
    torque_drift: float = 0.0001
    force_range: float = 200.0
    torque_range: float = 10.0

    def __post_init__(self) -> None:
        for name in ("force_noise", "torque_noise", "force_drift", "torque_drift"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"SensorModel.{name} must be >= 0, got {getattr(self, name)}")
        for name in ("force_range", "torque_range"):
            if not getattr(self, name) > 0:
                raise ValueError(f"SensorModel.{name} must be > 0, got {getattr(self, name)}")

    @classmethod
    def ideal(cls) -> SensorModel:
        """No noise, no drift, a range no task reaches: the exact (averaged, tared) wrench."""
        return cls(0.0, 0.0, 0.0, 0.0, 1e9, 1e9)


class WrenchSensor:
    """Turns per-period mean wrenches into readings; ``reset`` sets the tare and zeroes the drift."""

    def __init__(self, model: SensorModel, rng: np.random.Generator) -> None:
        self.model = model
        self.rng = rng
        self.tare = np.zeros(6)
        self.bias = np.zeros(6)
        self._noise = np.array([model.force_noise] * 3 + [model.torque_noise] * 3)
        self._drift = np.array([model.force_drift] * 3 + [model.torque_drift] * 3)
        self._range = np.array([model.force_range] * 3 + [model.torque_range] * 3)

    def reset(self, tare: np.ndarray) -> None:
        self.tare = np.asarray(tare, dtype=np.float64).copy()
        self.bias = np.zeros(6)

    def read(self, mean_wrench: np.ndarray) -> np.ndarray:
        """The reading [6] (float32) for the exact mean wrench of one control period."""
        self.bias += self.rng.normal(size=6) * self._drift
        reading = mean_wrench - self.tare + self.bias + self.rng.normal(size=6) * self._noise
        return np.clip(reading, -self._range, self._range).astype(np.float32)
