"""Transducers and A/D conversion as seen by the controller.

* position transducers (Celesco PT1DC) on carrier and base: volts = S_x * X
  with X [m] from nominal, S_x = 0.2 V/in;
* pressure transducer (MSP-300) on the air spring: volts = S_p * (Ps - Pa),
  S_p = 0.016 V/psi (gauge);
* each channel gets Gaussian noise (seeded) and is quantized by the A/D
  converter (``adc_bits`` over +-``adc_range``; 0 bits = no quantization) and
  clipped to its range.

:meth:`Transducers.read` returns volts; :meth:`to_si` converts back to the
engineering units a controller uses (m, m, Pa gauge).
"""

from __future__ import annotations

import numpy as np

from .params import SensorParams


class Transducers:
    """Carrier position, base position and spring gauge pressure, in volts."""

    channels = ("xs", "xd", "ps_gauge")

    def __init__(self, params: SensorParams, n_samples: int, rng: np.random.Generator) -> None:
        self.sx = params.position_sensitivity
        self.sp = params.pressure_sensitivity
        self.range = params.adc_range
        self.lsb = 2.0 * params.adc_range / 2**params.adc_bits if params.adc_bits else 0.0
        self.n_samples = n_samples
        noise = rng.normal(0.0, params.noise_rms, size=(n_samples, 3)) if params.noise_rms > 0 else np.zeros((n_samples, 3))
        self._noise = noise.tolist()
        self._k = 0

    def reset(self) -> None:
        """Start the noise sequence again (same seed, same samples)."""
        self._k = 0

    def read(self, xs: float, xd: float, ps_gauge: float) -> tuple[float, float, float]:
        """One A/D sample of the three transducers [V] (at most ``n_samples`` per run).

        Written out per channel: the simulator calls it every control sample.
        """
        n0, n1, n2 = self._noise[self._k]
        self._k += 1
        lim, lsb, sx = self.range, self.lsb, self.sx
        a, b, c = sx * xs + n0, sx * xd + n1, self.sp * ps_gauge + n2
        if not (-lim <= a <= lim and -lim <= b <= lim and -lim <= c <= lim):
            a, b, c = (lim if v > lim else (-lim if v < -lim else v) for v in (a, b, c))
        if lsb:
            return round(a / lsb) * lsb, round(b / lsb) * lsb, round(c / lsb) * lsb
        return a, b, c

    def to_si(self, v_xs: float, v_xd: float, v_ps: float) -> tuple[float, float, float]:
        """Volts back to (Xs [m], Xd [m], Ps gauge [Pa])."""
        return v_xs / self.sx, v_xd / self.sx, v_ps / self.sp
