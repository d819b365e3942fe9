"""Safety monitor: speed, force and joint limits, divergence, and an online vibration index.

Vibration index. Voluntary human guidance lives below a few hertz (writing and guidance
movements, seed 000 Section VII; seed 001 Section 3); the incipient instability of a pHRI loop
shows up as oscillation of tool force and velocity above that band (the vibrations felt by the
operator in Section V of 000). Each step the monitor high-passes the tool velocity and the
force estimate (fourth-order Butterworth, cut-off ``band_hz``), keeps exponentially weighted
mean squares over ``window_s`` and forms

    nu = sqrt( <|v_hp|^2> / v_ref^2 + <|f_hp|^2> / f_ref^2 )

a dimensionless index: about 1 when the high-frequency content reaches ``v_ref`` (m/s RMS) or
``f_ref`` (N RMS). Above ``fallback_threshold`` the optional fallback raises the damping; above
``stop_threshold`` for ``stop_hold_s`` the trial is stopped as unstable.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit
from numpy.typing import NDArray

from study.control.butterworth import butter_highpass_sos, sosfilt_zi  # scipy.signal's, without its import
from study.control.controller import ControlOutput

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SafetyLimits:
    """Thresholds of the safety monitor (SI units).

    Attributes:
        max_speed_m_s: Cartesian tool speed that triggers a stop.
        max_force_n: Norm of the estimated external force that triggers a stop.
        q_min_rad, q_max_rad: Joint range (the robot's limits); a joint beyond stops the trial.
        max_excursion_m: Divergence: tool farther than this from its start position.
        band_hz: Upper edge of voluntary motion; content above it counts as vibration.
        window_s: Averaging time of the vibration index.
        v_ref_m_s, f_ref_n: Normalisation of the index (RMS above the band).
        fallback_threshold: Index above which the damping fallback acts (if enabled).
        fallback_factor: Damping multiplier applied by the fallback.
        fallback_enabled: Whether the fallback raises the damping.
        stop_threshold: Index above which, held for ``stop_hold_s``, the trial is unstable.
        stop_hold_s: How long the index must stay above ``stop_threshold``.
        growth_window_s, growth_factor, growth_windows, growth_min_speed_m_s, growth_reversals:
            The growth detector of `SafetyMonitor` (oscillations below ``band_hz``).
    """

    max_speed_m_s: float = 1.5
    max_force_n: float = 150.0
    q_min_rad: tuple[float, ...] = ()
    q_max_rad: tuple[float, ...] = ()
    max_excursion_m: float = 1.0
    band_hz: float = 5.0
    window_s: float = 0.2
    v_ref_m_s: float = 0.01
    f_ref_n: float = 1.0
    fallback_threshold: float = 1.0
    fallback_factor: float = 1.5
    fallback_enabled: bool = False
    stop_threshold: float = 8.0
    stop_hold_s: float = 0.3
    growth_window_s: float = 0.75
    growth_factor: float = 1.25
    growth_windows: int = 3
    growth_min_speed_m_s: float = 0.05
    growth_reversals: int = 2

    def __post_init__(self) -> None:
        for name in ("max_speed_m_s", "max_force_n", "max_excursion_m", "band_hz", "window_s",
                     "v_ref_m_s", "f_ref_n", "stop_threshold"):  # fmt: skip
            if getattr(self, name) <= 0:
                raise ValueError(f"safety.{name} must be > 0, got {getattr(self, name)}")
        if self.fallback_factor < 1:
            raise ValueError(f"safety.fallback_factor must be >= 1, got {self.fallback_factor}")


@dataclass(frozen=True)
class Verdict:
    """The monitor's decision for one step."""

    stop: bool = False
    status: Literal["completed", "unstable", "limit", "failed"] = "completed"
    reason: str = ""
    raise_damping: bool = False
    damping_factor: float = 1.0


_OK = Verdict()


class HighPass:
    """Fourth-order Butterworth high-pass (two biquads) applied to a 3-vector, sample by sample."""

    def __init__(self, cutoff_hz: float, dt_s: float, order: int = 4) -> None:
        nyquist = 0.5 / dt_s
        if cutoff_hz >= nyquist:
            raise ValueError(f"high-pass cut-off {cutoff_hz} Hz is above Nyquist {nyquist} Hz")
        sos, self._zi = _design(order, cutoff_hz / nyquist)
        self.sos = sos.copy()
        self.z = np.zeros((self.sos.shape[0], 2, 3))
        self._primed = False

    def __call__(self, x: FloatArray) -> FloatArray:
        if not self._primed:  # start at steady state: a constant input gives zero output
            zi = self._zi
            self.z = zi[:, :, None] * x[None, None, :]
            self._primed = True
        return _sos_step(self.sos, self.z, np.asarray(x, dtype=np.float64))


@functools.lru_cache(maxsize=32)
def _design(order: int, wn: float) -> tuple[FloatArray, FloatArray]:
    """The sections and their steady-state initial conditions (`butter_highpass_sos`,
    `sosfilt_zi`), designed once per process and cut-off (two filters per trial; ~0.8 ms each)."""
    sos = butter_highpass_sos(order, wn)
    zi = sosfilt_zi(sos)
    sos.flags.writeable = False
    zi.flags.writeable = False
    return sos, zi


@njit(cache=True)
def _sos_step(sos: FloatArray, z: FloatArray, x: FloatArray) -> FloatArray:
    """One sample of a cascade of biquads (transposed direct form II), state z updated in place.

    Element by element with scalars: the same arithmetic as the vectorised form, without its
    temporary arrays (a dozen allocations per call)."""
    y = np.empty(x.shape[0])
    for j in range(x.shape[0]):
        s = x[j]
        for k in range(sos.shape[0]):
            b0, b1, b2, a1, a2 = sos[k, 0], sos[k, 1], sos[k, 2], sos[k, 4], sos[k, 5]
            out = b0 * s + z[k, 0, j]
            z[k, 0, j] = b1 * s - a1 * out + z[k, 1, j]
            z[k, 1, j] = b2 * s - a2 * out
            s = out
        y[j] = s
    return y


# Verdict codes of `_check_kernel`.
_OK_CODE, _NONFINITE, _SPEED, _FORCE, _JOINT, _EXCURSION, _VIBRATION, _GROWTH, _FALLBACK = range(9)
# Layout of the monitor's scalar state vector.
_MS_V, _MS_F, _ABOVE, _COOL, _PEAK, _WIN_T, _WIN_PEAK, _PREV_PEAK, _GROW_N = range(9)
_REV, _SIGN, _AXPEAK = 9, 12, 15  # per-axis reversal counts, last signs, window peaks (3 each)
_STATE_SIZE = 18


@njit(cache=True)
def _check_kernel(
    q: FloatArray, x: FloatArray, v: FloatArray, f: FloatArray, command: FloatArray,
    x0: FloatArray, q_min: FloatArray, q_max: FloatArray, lim: FloatArray,
    sos: FloatArray, zv: FloatArray, zf: FloatArray, st: FloatArray, dt: float,
) -> tuple[int, float, float]:  # fmt: skip
    """One step of the monitor: returns (code, value, vibration index); state updated in place.

    lim = [max_speed, max_force, max_excursion, alpha, v_ref, f_ref, stop_threshold, stop_hold,
    fallback_enabled, fallback_threshold, window, growth_window, growth_factor, growth_windows,
    growth_min_speed, growth_reversals].
    """
    total = 0.0
    for k in range(3):
        total += x[k] + v[k]
    for k in range(command.shape[0]):
        total += command[k]
    if not np.isfinite(total):
        return _NONFINITE, 0.0, st[_PEAK]
    vh = _sos_step(sos, zv, v)
    fh = _sos_step(sos, zf, f)
    a = lim[3]
    st[_MS_V] += a * (np.sum(vh * vh) - st[_MS_V])
    st[_MS_F] += a * (np.sum(fh * fh) - st[_MS_F])
    nu = np.sqrt(st[_MS_V] / lim[4] ** 2 + st[_MS_F] / lim[5] ** 2)
    st[_PEAK] = max(st[_PEAK], nu)
    if nu > lim[6]:
        st[_ABOVE] += dt
    else:
        st[_ABOVE] = 0.0
    speed = np.sqrt(np.sum(v * v))
    if speed > lim[0]:
        return _SPEED, speed, nu
    force = np.sqrt(np.sum(f * f))
    if force > lim[1]:
        return _FORCE, force, nu
    for j in range(q.shape[0]):
        if q[j] < q_min[j] or q[j] > q_max[j]:
            return _JOINT, float(j), nu
    dx = x - x0
    excursion = np.sqrt(np.sum(dx * dx))
    if excursion > lim[2]:
        return _EXCURSION, excursion, nu
    if st[_ABOVE] >= lim[7]:
        return _VIBRATION, nu, nu
    # Growing oscillation below the vibration band: over consecutive windows the velocity keeps
    # reversing and its peak keeps growing by a factor.
    threshold = 0.2 * lim[14]
    for k in range(3):
        if abs(v[k]) > threshold:
            sign = 1.0 if v[k] > 0 else -1.0
            if st[_SIGN + k] != 0.0 and sign != st[_SIGN + k]:
                st[_REV + k] += 1.0
            st[_SIGN + k] = sign
        st[_AXPEAK + k] = max(st[_AXPEAK + k], abs(v[k]))
    st[_WIN_PEAK] = max(st[_WIN_PEAK], speed)
    st[_WIN_T] += dt
    if st[_WIN_T] >= lim[11]:
        axis = 0
        for k in range(1, 3):
            if st[_AXPEAK + k] > st[_AXPEAK + axis]:
                axis = k
        grew = st[_PREV_PEAK] > 0 and st[_WIN_PEAK] > lim[12] * st[_PREV_PEAK]
        if grew and st[_REV + axis] >= lim[15]:
            st[_GROW_N] += 1.0
        else:
            st[_GROW_N] = 0.0
        st[_PREV_PEAK] = st[_WIN_PEAK]
        peak = st[_WIN_PEAK]
        st[_WIN_PEAK] = 0.0
        st[_WIN_T] = 0.0
        for k in range(3):
            st[_REV + k] = 0.0
            st[_AXPEAK + k] = 0.0
        if st[_GROW_N] >= lim[13] and peak > lim[14]:
            return _GROWTH, peak, nu
    st[_COOL] = max(0.0, st[_COOL] - dt)
    if lim[8] > 0 and nu > lim[9] and st[_COOL] == 0.0:
        st[_COOL] = lim[10]
        return _FALLBACK, nu, nu
    return _OK_CODE, 0.0, nu


class SafetyMonitor:
    """Checks each control step; see the module docstring for the vibration index.

    Besides the vibration index, a growth detector catches oscillations below the vibration band
    (as the 1-2 Hz instability of an admittance loop with a stiff, delayed arm, 001 Section 5.4):
    over ``growth_windows`` consecutive windows of ``growth_window_s`` the tool velocity along the
    window's dominant axis reverses at least ``growth_reversals`` times per window and the peak
    speed grows by ``growth_factor`` each time, ending above ``growth_min_speed_m_s``. Voluntary
    motion does not grow geometrically for that long while reversing (a guided figure reverses
    along one axis about once per stroke).
    """

    def __init__(self, limits: SafetyLimits) -> None:
        self.limits = limits
        self.vibration_index = 0.0
        self.peak_vibration_index = 0.0
        self._dt = 0.001
        self._x0: FloatArray | None = None
        n = len(limits.q_min_rad)
        self._q_min = np.asarray(limits.q_min_rad, dtype=float) if n else np.full(1, -np.inf)
        self._q_max = np.asarray(limits.q_max_rad, dtype=float) if n else np.full(1, np.inf)
        self._q_check = n > 0

    def reset(self, dt_s: float) -> None:
        lim = self.limits
        self._dt = dt_s
        self._hp_v = HighPass(lim.band_hz, dt_s)
        self._hp_f = HighPass(lim.band_hz, dt_s)
        self._lim = np.array(
            [lim.max_speed_m_s, lim.max_force_n, lim.max_excursion_m, min(1.0, dt_s / lim.window_s),
             lim.v_ref_m_s, lim.f_ref_n, lim.stop_threshold, lim.stop_hold_s,
             1.0 if lim.fallback_enabled else 0.0, lim.fallback_threshold, lim.window_s,
             lim.growth_window_s, lim.growth_factor, float(lim.growth_windows),
             lim.growth_min_speed_m_s, float(lim.growth_reversals)],
            dtype=float,
        )  # fmt: skip
        self._st = np.zeros(_STATE_SIZE)
        self._x0 = None
        self.vibration_index = 0.0
        self.peak_vibration_index = 0.0

    def check(
        self, q: FloatArray, x: FloatArray, v: FloatArray, f_applied: FloatArray, out: ControlOutput
    ) -> Verdict:
        """Update the vibration index and test every limit; the first violated one wins."""
        if self._x0 is None:
            self._x0 = np.array(x, dtype=float)
            for hp, sig in ((self._hp_v, v), (self._hp_f, out.force_estimate_n)):
                hp(np.asarray(sig, dtype=float))  # primes the filter at the first sample
        qq = q if self._q_check else np.zeros(1)
        code, value, nu = _check_kernel(
            qq, x, v, out.force_estimate_n, out.command, self._x0, self._q_min, self._q_max,
            self._lim, self._hp_v.sos, self._hp_v.z, self._hp_f.z, self._st, self._dt,
        )  # fmt: skip
        self.vibration_index = nu
        self.peak_vibration_index = self._st[_PEAK]
        if code == _OK_CODE:
            return _OK
        return self._verdict(code, value, q, nu)

    def _verdict(self, code: int, value: float, q: FloatArray, nu: float) -> Verdict:
        lim = self.limits
        if code in (_SPEED, _FORCE) and self._st[_ABOVE] >= 0.5 * lim.stop_hold_s:
            what = "speed" if code == _SPEED else "force"
            unit = "m/s" if code == _SPEED else "N"
            return Verdict(
                True,
                "unstable",
                f"{what} limit hit while vibrating: {value:.3f} {unit}, vibration index {nu:.1f}",
            )
        if code == _NONFINITE:
            return Verdict(True, "unstable", "divergence: non-finite state or command")
        if code == _SPEED:
            return Verdict(True, "limit", f"speed limit: {value:.4f} m/s > {lim.max_speed_m_s:g} m/s")
        if code == _FORCE:
            return Verdict(True, "limit", f"force limit: {value:.2f} N > {lim.max_force_n:g} N")
        if code == _JOINT:
            j = int(value)
            return Verdict(True, "limit", f"joint limit: joint {j + 1} at {np.degrees(q[j]):.1f} deg")
        if code == _EXCURSION:
            return Verdict(
                True, "unstable", f"divergence: tool {value:.2f} m from start > {lim.max_excursion_m} m"
            )
        if code == _VIBRATION:
            return Verdict(
                True,
                "unstable",
                f"vibration index {value:.2f} > {lim.stop_threshold} for {lim.stop_hold_s} s",
            )
        if code == _GROWTH:
            return Verdict(
                True,
                "unstable",
                f"growing oscillation: tool speed peaks grew {lim.growth_factor}x per "
                f"{lim.growth_window_s} s window for {lim.growth_windows} windows (peak {value:.3f} m/s)",
            )
        return Verdict(raise_damping=True, damping_factor=lim.fallback_factor)
