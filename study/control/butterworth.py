"""Digital Butterworth high-pass as second-order sections, without scipy.signal.

The safety monitor's oscillation detector band-passes speed and force through a 4th-order
Butterworth high-pass (`study.control.safety.HighPass`). Importing scipy.signal for its two
functions cost about 0.5-1 s of every `study run` (issue 13: a 1 s trial must start and finish in
under 1.5 s), so the design is done here with numpy, step for step as scipy.signal 1.17 does it
(`butter(order, wn, btype="highpass", output="sos")`: analog prototype `buttap`, `lp2hp_zpk` at the
pre-warped frequency, `bilinear_zpk` with fs = 2, `zpk2sos` with "nearest" pairing; and
`sosfilt_zi`), in the same floating-point operations and order, so the coefficients are the same
numbers to the last bit (tests/test_butterworth.py compares them with scipy.signal).
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

_TOL = 100 * np.finfo(np.float64).eps
"""Relative tolerance of scipy's `_cplxreal` for calling a pole real."""


def _poly(roots: NDArray[Any]) -> NDArray[Any]:
    """Coefficients of prod (x - r), highest power first (numpy.poly / scipy's `_pu.poly`);
    real when the roots are conjugate pairs."""
    a = np.ones((1,), dtype=roots.dtype)
    one = np.ones_like(roots[0])
    for root in roots:
        a = np.convolve(a, np.stack((one, -root)), mode="full")
    if np.iscomplexobj(a):
        r = np.asarray(roots, dtype=np.complex128)
        if np.all(np.sort(np.imag(r)) == np.sort(np.imag(np.conj(r)))):
            a = np.asarray(np.real(a), copy=True)
    return a


def _upper_poles(p: ComplexArray) -> ComplexArray:
    """The complex poles with positive imaginary part, averaged with their conjugates and ordered
    by real part (scipy's `_cplxreal`, for a set without real poles)."""
    p = p[np.lexsort((abs(p.imag), p.real))]
    if np.any(abs(p.imag) <= _TOL * abs(p)):
        raise ValueError("a Butterworth high-pass of even order has no real pole")
    zp, zn = p[p.imag > 0], p[p.imag < 0]
    same_real = np.diff(zp.real) <= _TOL * abs(zp[:-1])
    diffs = np.diff(np.concatenate(([0], same_real, [0])))
    for start, stop in zip(np.nonzero(diffs > 0)[0], np.nonzero(diffs < 0)[0] + 1, strict=True):
        for chunk in (zp[start:stop], zn[start:stop]):
            chunk[...] = chunk[np.lexsort([abs(chunk.imag)])]
    return np.asarray((zp + zn.conj()) / 2)


def butter_highpass_sos(order: int, wn: float) -> FloatArray:
    """Second-order sections (n x 6: b0 b1 b2 1 a1 a2) of the digital Butterworth high-pass of
    even ``order`` with cut-off ``wn`` as a fraction of Nyquist (0 < wn < 1); the same numbers as
    ``scipy.signal.butter(order, wn, btype="highpass", output="sos")``.

    Raises:
        ValueError: ``order`` not a positive even integer, or ``wn`` outside (0, 1).
    """
    if int(order) != order or order < 2 or order % 2:
        raise ValueError(f"Butterworth order must be a positive even integer, got {order!r}")
    w = np.asarray(wn, dtype=np.float64)
    if not 0.0 < float(w) < 1.0:
        raise ValueError(f"digital cut-off must satisfy 0 < wn < 1 (fraction of Nyquist), got {wn!r}")
    m = np.arange(-order + 1, order, 2, dtype=np.float64)
    p = -np.exp(1j * np.pi * m / (2 * order))  # analog prototype (buttap)
    fs = 2.0
    wo = float(2 * fs * np.tan(np.pi * w / fs))  # pre-warped cut-off
    z_hp = np.concatenate((np.asarray([], dtype=np.float64) / 1.0, np.zeros(order)))  # lp2hp_zpk
    p_hp = wo / p
    k_hp = 1.0 * np.real(np.prod(-np.asarray([], dtype=np.float64)) / np.prod(-p))
    fs2 = 2.0 * fs  # bilinear_zpk
    z_z = (fs2 + z_hp) / (fs2 - z_hp)
    p_z = cast(ComplexArray, (fs2 + p_hp) / (fs2 - p_hp))
    k_z = k_hp * np.real(np.prod(fs2 - z_hp) / np.prod(fs2 - p_hp))
    return _sections(z_z, p_z, float(k_z))


def _sections(z: FloatArray, p: ComplexArray, k: float) -> FloatArray:
    """zpk2sos ("nearest") for real zeros and complex-conjugate poles: the pole closest to the
    unit circle goes to the last section, with the two zeros nearest it; the gain to the first."""
    zeros = np.sort(z.real)  # _cplxreal of real zeros: sorted real parts
    poles = _upper_poles(p)
    sos = np.zeros((poles.size, 6))
    for si in range(poles.size - 1, -1, -1):
        i = int(np.argmin(np.abs(1 - np.abs(poles))))
        p1 = poles[i]
        poles = np.delete(poles, i)
        pair = []
        for _ in range(2):
            j = int(np.argmin(np.abs(zeros - p1)))
            pair.append(zeros[j])
            zeros = np.delete(zeros, j)
        b = np.multiply(np.asarray(1.0), _poly(np.asarray(pair)))
        a = _poly(np.asarray([p1, p1.conj()]))
        sos[si, 3 - len(b) : 3] = b
        sos[si, 6 - len(a) : 6] = a
    sos[0][:3] *= k
    return sos


def sosfilt_zi(sos: FloatArray) -> FloatArray:
    """Initial state (n x 2) of each section for the steady state of a unit step input (the same
    numbers as ``scipy.signal.sosfilt_zi``): zi = (I - A^T)^-1 (b[1:] - a[1:] b0) per section,
    scaled by the DC gain of the sections before it."""
    zi = np.empty((sos.shape[0], 2), dtype=sos.dtype)
    scale = 1.0
    for section in range(sos.shape[0]):
        b, a = sos[section, :3], sos[section, 3:]
        if a[0] != 1.0:
            b, a = b / a[0], a / a[0]
        companion = np.zeros((2, 2), dtype=a.dtype)
        companion[0, :] = -a[1:] / a[0]
        companion[1, 0] = 1.0
        i_minus_a = np.eye(2) - companion.T
        zi[section, ...] = scale * np.linalg.solve(i_minus_a, b[1:] - a[1:] * b[0])
        scale *= np.sum(b) / np.sum(a)
    return zi
