"""Signal estimators the controllers run on sampled transducer readings.

The position transducers give displacement only, with noise (2 mV rms default
= 0.25 mm at 0.2 V/in) and 16-bit quantization, so velocities are estimated:

* :class:`StateVariableFilter` - a second-order low-pass of the position whose
  two states are the filtered position and its derivative. Continuous model
  ``x'' = wc^2 (u - x) - 2 zeta wc x'`` (Butterworth, zeta = 1/sqrt 2), i.e.
  position ``H(s) = wc^2 / (s^2 + 2 zeta wc s + wc^2)`` and velocity
  ``s H(s)``: an exact differentiator below ``f_c`` rolling off above it.
  Tustin-discretized at the controller rate. The bandwidth ``f_c`` is the
  -3 dB corner of the position output; the velocity lags the true one by
  ``~ 2 zeta f/f_c`` rad at frequency ``f`` (0.12 rad at 11 rad/s for 20 Hz).
  With the default sensor noise, 20 Hz gives about 7 mm/s rms velocity noise
  per transducer (see :meth:`StateVariableFilter.noise_gain`).
* :class:`AmplitudeEstimator` - the excitation amplitude from the measured base
  displacement as sqrt(2) x its running RMS about its running mean
  (exponential windows with time constant ``tau``): the amplitude of the sine
  with the same power. It selects the row of the Appendix D mapping.
"""

from __future__ import annotations

import math

from .discrete import DiscreteLTI

BUTTERWORTH_DAMPING = 1.0 / math.sqrt(2.0)


class StateVariableFilter:
    """Filtered position and velocity from sampled positions.

    Parameters
    ----------
    rate : float
        Sample rate [Hz].
    bandwidth : float
        -3 dB corner ``f_c`` of the position low-pass [Hz]; must be below the
        Nyquist frequency.
    damping : float
        Damping ratio of the filter poles (Butterworth by default).
    """

    def __init__(self, rate: float, bandwidth: float, damping: float = BUTTERWORTH_DAMPING) -> None:
        if not 0.0 < bandwidth < rate / 2.0:
            raise ValueError(f"velocity bandwidth {bandwidth:g} Hz must lie between 0 and the Nyquist frequency {rate / 2:g} Hz")
        self.rate, self.bandwidth, self.damping = rate, bandwidth, damping
        wc = 2.0 * math.pi * bandwidth
        a = [[0.0, 1.0], [-wc * wc, -2.0 * damping * wc]]
        b = [[0.0], [wc * wc]]
        c = [[1.0, 0.0], [0.0, 1.0]]
        d = [[0.0], [0.0]]
        self.block = DiscreteLTI.from_continuous(a, b, c, d, 1.0 / rate)
        self.step = self.block.step  # step(x) -> (x_filtered, v)
        self._started = False

    def reset(self, x0: float | None = None) -> None:
        """Rest at position ``x0`` (zero velocity); None: at the first sample."""
        if x0 is None:
            self.block.reset()
            self._started = False
        else:
            self.block.reset((x0,))
            self._started = True

    def update(self, x: float) -> tuple[float, float]:
        """Advance one sample with position ``x`` [m]; return (filtered x [m], velocity [m/s])."""
        if not self._started:
            self.block.reset((x,))
            self._started = True
        return self.step(x)

    def noise_gain(self) -> tuple[float, float]:
        """RMS of (position, velocity) outputs per unit RMS of white input noise.

        The velocity gain has units 1/s: multiply by the position noise [m rms]
        to get the velocity noise [m/s rms].
        """
        ad, bd, cd, dd = self.block.a, self.block.b, self.block.c, self.block.d
        n = int(50 * self.rate / self.bandwidth) + 1000  # impulse response, long past its decay
        acc = (dd[:, 0] ** 2).copy()
        x = bd[:, 0].copy()
        for _ in range(n):
            acc += (cd @ x) ** 2
            x = ad @ x
        return float(math.sqrt(acc[0])), float(math.sqrt(acc[1]))


class AmplitudeEstimator:
    """Running excitation amplitude: sqrt(2) x RMS about the running mean.

    Parameters
    ----------
    rate : float
        Sample rate [Hz].
    time_constant : float
        Time constant ``tau`` of the exponential mean and variance windows [s];
        a few periods of the slowest excitation component.
    """

    def __init__(self, rate: float, time_constant: float) -> None:
        if time_constant <= 0:
            raise ValueError("amplitude time constant must be positive")
        self.alpha = 1.0 - math.exp(-1.0 / (rate * time_constant))
        self.mean = 0.0
        self.var = 0.0
        self.amplitude = 0.0

    def reset(self) -> None:
        self.mean = 0.0
        self.var = 0.0
        self.amplitude = 0.0

    def update(self, x: float) -> float:
        """Advance with sample ``x`` [m]; return the amplitude estimate [m]."""
        a = self.alpha
        dev = x - self.mean
        self.mean += a * dev
        self.var += a * (dev * dev - self.var)
        self.amplitude = math.sqrt(2.0 * self.var) if self.var > 0.0 else 0.0
        return self.amplitude
