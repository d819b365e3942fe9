"""Identification of an arm behind a grip from its noise: the prediction-error fit.

The seed's regression (001 Section 5.1.2, `study.tasks.identification.identify_impedance`) fits
the handle force with one mass-damper-spring, F = M q'' + D q' + K q. A hand held on a handle is
not that: the hand mass m sits on the grip (stiffness k_g, damping d_g, the soft tissue of the
palm and fingers) and the arm (K, D of 001 eq. (1)) holds the hand, a share rho of its stiffness
acting through the involuntary reaction time tau (1: eq. (2) of 001, the whole of it), and the
arm's own motor noise w (a force) acts on the hand:

    m x_h'' = -(1 - rho) K x_h(t) - rho K x_h(t - tau) - D x_h' + b + w + F,
    F = k_g (q - x_h) + d_g (q' - x_h')      (the force the hand opposes to the handle: the
                                               grip's pull on the hand),

q the handle position, x_h the hand's (both from the log's first sample), b the arm's constant
force (its rest point); K and D act on the hand's x-y position and velocity and, through their
coupling terms K_xz, K_yz, D_xz, D_yz, on its z motion (the robot does not hold the handle
exactly in the plane). The handle's impedance then has a mode of the hand on its grip (~8 Hz for
1.5 kg on 3.6 kN/m) inside the band of the pulses, and least squares on M-D-K trades a negative K
against a doubled D.

The motor noise is what limits the estimate, so the fit models it (`fit_series`): the noise of
the synthetic subject (`study.subjects.subject.Subject`, step 5) is w_k = g_k z_k, z an
Ornstein-Uhlenbeck process sampled at the control period (AR(1): z_k = a z_(k-1) + sqrt(1 - a^2)
e_k, a = 1 - dt / tau_n, tau_n 30-100 ms) scaled by g_k = cv |f_k| + floor (f the arm's force),
plus an 8-12 Hz tremor. Given the grip, the hand's motion follows from the logged force and
handle motion alone (`hand_motion`: F = k_g (q - x_h) + d_g (q' - x_h') is a stable first-order
filter for x_h), so the noise force is known up to the arm's parameters (`noise_force`), and the
one-step prediction error of the measured force is its AR(1) innovation,

    eps_k = (z_k - a z_(k-1)) * GM(g) * (d_g + k_g dt) / m,    z = w / g,  g = 1 + c |f|,

(GM the geometric mean over the fitted samples: the Gaussian likelihood's log det of the weights;
dt (d_g + k_g dt) / m the gain from the noise force w_k to the force F_(k+1) the grip passes on,
its constant dt dropped). Minimising sum eps^2 over the arm, the grip, the delay and the noise's
pole a and slope c (`scipy.optimize.least_squares`) is the prediction-error (maximum-likelihood,
for Gaussian innovations) estimate. For the subject's discrete hand (semi-implicit Euler at the
log's period) the inversion is exact and the innovations are white; the tremor is left in them
(after whitening its 8-12 Hz line is ~15 % of the innovation sd, measured). K and D are
parametrised by their Cholesky factors, so they are symmetric and never negative definite (an
arm's passive stiffness and damping are; Mussa-Ivaldi et al. 1985 found the curl of the endpoint
stiffness negligible); m, k_g, d_g are positive by their bounds. K_xy = K_yx by this construction
(001 prints both, from an unconstrained regression).

Assumed: the force and the motion are logged without sensor noise (the simulated sensor's
``sensor_noise_n`` is 0); measurement noise would enter the grip inversion (an errors-in-variables
bias), which a real robot's log would need to be checked for. The inversion is the subject's
discrete step: a continuous hand logged at 2 ms costs m and D ~+7 % with noise (and fails
noise-free, where only the discretisation error is left); at 1 ms it is within 2 %
(docs/acceptance.md, Identification).

`simulate_force` (the output-error simulation of the hand from the handle motion) draws the
model's prediction of 001 Fig. 14.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from study.subjects.truth import principal_stiffness

FloatArray = NDArray[np.float64]
IndexArray = NDArray[np.intp]
"""Sample indices (`window_indices`)."""


def _lfilter() -> Any:
    """scipy.signal.lfilter, imported on first use: every `study run` imports the task modules
    (the stability design's check), and scipy.signal costs 0.5-0.8 s of its start (issue 13);
    scipy.optimize likewise, inside `fit_series`."""
    from scipy.signal import lfilter

    return lfilter

TAU_BOUNDS_S = (0.05, 0.20)
"""Range of the involuntary reaction time the fit may choose [s] (001 Section 3: 50-200 ms)."""
GRIP_STIFFNESS_BOUNDS_N_PER_M = (200.0, 1e5)
"""Range of the grip stiffness the fit may choose [N/m]."""
GRIP_DAMPING_BOUNDS_NS_PER_M = (1.0, 1e3)
"""Range of the grip damping the fit may choose [N s/m] (> 0: the grip inversion divides by it)."""
MASS_BOUNDS_KG = (0.05, 10.0)
"""Range of the hand mass the fit may choose [kg]."""
NOISE_POLE_BOUNDS = (0.0, 0.999)
"""Range of the AR(1) pole a of the motor noise per log sample (0.999 at 2 ms: a 2 s time constant)."""
NOISE_SLOPE_BOUNDS_PER_N = (0.0, 20.0)
"""Range of the noise's signal-dependent slope c = cv / floor [1/N]."""
TAU_STARTS_S = (0.06, 0.12, 0.18)
"""Delays the fit starts from (the best is kept) [s]."""
N_PARAMS = 19
"""K (3 Cholesky), D (3), m, k_g, d_g, rho, tau, noise pole a, noise slope c, arm force b (2),
and the coupling of the out-of-plane motion into the plane: K_xz, K_yz, D_xz, D_yz."""


@dataclass(frozen=True)
class SeriesFit:
    """An arm behind a grip, identified with its motor noise from pulse windows.

    Attributes:
        K: Arm stiffness (2, 2) [N/m], symmetric positive semi-definite.
        D: Arm damping (2, 2) [N s/m], symmetric positive semi-definite.
        mass_kg: Hand mass [kg].
        grip_stiffness_n_per_m, grip_damping_ns_per_m: The grip in series.
        reflex_fraction: Share of K acting through the delay tau_s.
        tau_s: Involuntary reaction time [s].
        noise_pole: AR(1) pole a of the motor noise per sample.
        noise_time_constant_s: The same as a time constant, dt / (1 - a) [s] (the subject's tau_n).
        noise_slope_per_n: Signal-dependent share c of the noise sd, cv / floor [1/N].
        noise_floor_n: The noise force's sd at zero force (the subject's floor times its
            noise factor) [N].
        rms_residual_n: RMS one-step prediction error of the force over the windows [N]
            (`prediction_error` times dt: the error of F_(k+1) predicted from the past).
        rms_force_n: RMS measured force (minus its first sample) over the windows [N].
        k_major_se_n_per_m, k_minor_se_n_per_m, k_angle_se_deg: Standard errors of the
            principal stiffnesses and the major axis's angle (the fit's Jacobian, delta method).
        theta: The fitted parameter vector (`N_PARAMS`), to start another fit from.
    """

    K: FloatArray
    D: FloatArray
    mass_kg: float
    grip_stiffness_n_per_m: float
    grip_damping_ns_per_m: float
    reflex_fraction: float
    tau_s: float
    noise_pole: float
    noise_time_constant_s: float
    noise_slope_per_n: float
    noise_floor_n: float
    rms_residual_n: float
    rms_force_n: float
    k_major_se_n_per_m: float
    k_minor_se_n_per_m: float
    k_angle_se_deg: float
    theta: FloatArray

    @property
    def M(self) -> FloatArray:
        """Hand mass as a (2, 2) matrix [kg] (isotropic)."""
        return self.mass_kg * np.eye(2)


@dataclass(frozen=True)
class PulseData:
    """Windows of equal length, stacked: handle q, q' (n, m, 2) and force F (n, m, 2), sample dt
    (the input of `simulate_force`)."""

    q_m: FloatArray
    v_m_s: FloatArray
    force_n: FloatArray
    dt_s: float


@dataclass(frozen=True)
class TestRecord:
    """One test's log at a constant sample period: x, y (the plane of the pulses) and z.

    z enters through the arm's coupling: the position-controlled robot does not hold the handle
    exactly in the plane (the Smart Six moved it 1.8 mm in z during 7 mm x pulses, with the arm's
    D_xz = 7 N s/m: without the coupling D_xx came out 10 % low with every other parameter at
    its truth).

    Attributes:
        q_m: Handle position (n, 3) [m] (any origin).
        v_m_s: Handle velocity (n, 3) [m/s].
        force_n: Force the hand opposes to the handle (n, 3) [N] (minus the logged force on it).
        dt_s: Sample period [s].
    """

    q_m: FloatArray
    v_m_s: FloatArray
    force_n: FloatArray
    dt_s: float

    def __post_init__(self) -> None:
        n = len(self.q_m)
        if self.v_m_s.shape != (n, 3) or self.force_n.shape != (n, 3) or self.q_m.shape != (n, 3):
            raise ValueError("q, v and force must all be (n, 3)")
        if not self.dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {self.dt_s}")


def window_indices(n_samples: int, starts: Sequence[int], window_samples: int) -> IndexArray:
    """Sample indices of the windows [start, start + window_samples) the fit uses; a window needs
    the sample before it (the AR(1) innovation) and the one after it (the hand's acceleration),
    so windows are clipped to [1, n - 2]."""
    parts = [np.arange(max(s, 1), min(s + window_samples, n_samples - 1)) for s in starts]
    parts = [p for p in parts if len(p)]
    if not parts:
        raise ValueError("no pulse window inside the log")
    return np.concatenate(parts)


def _sym(a: float, b: float, c: float) -> FloatArray:
    """L L^T with L = [[a, 0], [b, c]]."""
    return np.array([[a * a, a * b], [a * b, b * b + c * c]])


def _chol(S: FloatArray) -> tuple[float, float, float]:
    """Cholesky parameters (a, b, c) of a symmetric matrix (projected onto PSD first)."""
    w, V = np.linalg.eigh(0.5 * (S + S.T))
    S = (V * np.maximum(w, 1e-6 * max(float(w.max()), 1.0))) @ V.T
    L = np.linalg.cholesky(S)
    return float(L[0, 0]), float(L[1, 0]), float(L[1, 1])


def simulate_force(
    data: PulseData,
    K: FloatArray,
    D: FloatArray,
    mass_kg: float,
    k_g: float,
    d_g: float,
    rho: float,
    tau_s: float,
) -> FloatArray:
    """Force (n, m, 2) [N] the model hand opposes to the measured handle motion (module docstring)."""
    q, v, dt = data.q_m, data.v_m_s, data.dt_s
    n, m, _ = q.shape
    lag = tau_s / dt
    i0 = int(np.floor(lag))
    w = lag - i0
    x = np.zeros((n, 2))
    u = np.zeros((n, 2))
    hist = np.zeros((m, n, 2))  # the hand's past positions (0 before the onset)
    out = np.empty((n, m, 2))
    KI = (1.0 - rho) * K
    KR = rho * K
    a_per = dt / mass_kg
    for k in range(m):
        hist[k] = x
        j = k - i0
        xd = np.zeros((n, 2))
        if j >= 0:
            xd = (1.0 - w) * hist[j]
            if j - 1 >= 0:
                xd = xd + w * hist[j - 1]
        F = k_g * (q[:, k] - x) + d_g * (v[:, k] - u)
        out[:, k] = F
        f_arm = -x @ KI.T - xd @ KR.T - u @ D.T
        u = u + a_per * (f_arm + F)
        x = x + dt * u
    return out




def hand_motion(rec: TestRecord, k_g: float, d_g: float) -> tuple[FloatArray, FloatArray]:
    """The hand's position and velocity (n, 3) [m, m/s] behind the grip, from the logged handle
    motion and force alone (module docstring): F_k = k_g (q_k - x_k) + d_g (q'_k - v_k) with the
    semi-implicit Euler step x_k = x_(k-1) + dt v_k of the subject's hand gives

        x_k = p x_(k-1) + dt (k_g q_k + d_g q'_k - F_k) / (k_g dt + d_g),  p = d_g / (k_g dt + d_g),

    a stable first-order filter (p < 1), started at rest on the grip (x_0 = q_0 - F_0 / k_g); its
    start is forgotten within ~d_g / k_g (10 ms at 3 kN/m and 30 N s/m)."""
    dt = rec.dt_s
    den = k_g * dt + d_g
    pole = d_g / den
    u = (k_g * rec.q_m + d_g * rec.v_m_s - rec.force_n) * (dt / den)
    x0 = rec.q_m[0] - rec.force_n[0] / k_g
    x = np.empty_like(rec.q_m)
    x[0] = x0
    for j in range(x.shape[1]):
        x[1:, j] = _lfilter()([1.0], [1.0, -pole], u[1:, j], zi=np.array([pole * x0[j]]))[0]
    v = np.empty_like(x)
    v[0] = rec.v_m_s[0]
    v[1:] = np.diff(x, axis=0) / dt
    return x, v


def _unpack(theta: FloatArray) -> tuple[FloatArray, FloatArray, float, float, float, float, float]:
    K = _sym(*theta[0:3])
    D = _sym(*theta[3:6])
    return K, D, float(theta[6]), float(theta[7]), float(theta[8]), float(theta[9]), float(theta[10])


def noise_force(
    rec: TestRecord, theta: FloatArray, idx: IndexArray
) -> tuple[FloatArray, FloatArray]:
    """The motor noise force w (len(idx), 2) [N] on the hand at samples ``idx`` under parameters
    ``theta`` (`N_PARAMS`), and the arm's force f (same shape) the model gives there:
    w_k = m (v_(k+1) - v_k) / dt - F_k - f_k, f_k = b - (1 - rho) K x_k - rho K x(t_k - tau) - D v_k
    in the plane (K, D: 2 x 3, the plane's block and its coupling to z; the delayed position
    interpolated linearly between samples; the log's first position before it starts)."""
    K2, D2, m, k_g, d_g, rho, tau = _unpack(theta)
    b = theta[13:15]
    K = np.hstack([K2, theta[15:17, None]])
    D = np.hstack([D2, theta[17:19, None]])
    x, v = hand_motion(rec, k_g, d_g)
    x = x - rec.q_m[0]
    i = np.asarray(idx, dtype=int)
    lag = tau / rec.dt_s
    i0 = int(np.floor(lag))
    frac = lag - i0
    j0 = np.maximum(i - i0, 0)
    j1 = np.maximum(i - i0 - 1, 0)
    xd = (1.0 - frac) * x[j0] + frac * x[j1]
    f = b - ((1.0 - rho) * x[i] + rho * xd) @ K.T - v[i] @ D.T
    acc = (v[i + 1, :2] - v[i, :2]) / rec.dt_s
    return m * acc - rec.force_n[i, :2] - f, f


def prediction_error(rec: TestRecord, theta: FloatArray, idx: IndexArray) -> FloatArray:
    """One-step prediction errors (len(idx) * 2,) [N] of the measured force (module docstring):
    the AR(1) innovation of w / g, scaled by the geometric mean of g and by (d_g + k_g dt) / m."""
    m, k_g, d_g = float(theta[6]), float(theta[7]), float(theta[8])
    a, c = float(theta[11]), float(theta[12])
    i = np.asarray(idx, dtype=int)
    w, f = noise_force(rec, theta, np.concatenate([i - 1, i]))
    g = 1.0 + c * np.linalg.norm(f, axis=1)
    z = w / g[:, None]
    n = len(i)
    xi = z[n:] - a * z[:n]
    gm = float(np.exp(np.mean(np.log(g[n:]))))
    return (xi * (gm * (d_g + k_g * rec.dt_s) / m)).ravel()


def _bounds() -> tuple[FloatArray, FloatArray]:
    # the Cholesky factors are unbounded (L L^T is positive semi-definite whatever their sign): a
    # bound at 0 on the diagonal held the fit where the minor eigenvalue's gradient vanishes
    # (k_minor ~ c^2), and it stayed at k_minor = 0 on 8 of 30 bascetta2020 tests
    lo = np.array([-np.inf] * 6 + [MASS_BOUNDS_KG[0], GRIP_STIFFNESS_BOUNDS_N_PER_M[0],
                   GRIP_DAMPING_BOUNDS_NS_PER_M[0], 0.0, TAU_BOUNDS_S[0], NOISE_POLE_BOUNDS[0],
                   NOISE_SLOPE_BOUNDS_PER_N[0]] + [-np.inf] * 6)  # fmt: skip
    hi = np.array([np.inf] * 6 + [MASS_BOUNDS_KG[1], GRIP_STIFFNESS_BOUNDS_N_PER_M[1],
                   GRIP_DAMPING_BOUNDS_NS_PER_M[1], 1.0, TAU_BOUNDS_S[1], NOISE_POLE_BOUNDS[1],
                   NOISE_SLOPE_BOUNDS_PER_N[1]] + [np.inf] * 6)  # fmt: skip
    return lo, hi


def start_theta(
    K0: FloatArray | None = None,
    D0: FloatArray | None = None,
    mass0_kg: float = 1.5,
    grip0_n_per_m: float = 3000.0,
    grip_damping0_ns_per_m: float = 30.0,
    rho0: float = 0.3,
    tau0_s: float = 0.12,
    noise_pole0: float = 0.95,
    noise_slope0_per_n: float = 0.3,
) -> FloatArray:
    """A starting parameter vector: a generic arm (K0, D0: 300/100 and 30/20 on the diagonal)."""
    K0 = np.diag([300.0, 100.0]) if K0 is None else K0
    D0 = np.diag([30.0, 20.0]) if D0 is None else D0
    return np.array([*_chol(K0), *_chol(D0), mass0_kg, grip0_n_per_m, grip_damping0_ns_per_m, rho0,
                     tau0_s, noise_pole0, noise_slope0_per_n, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # fmt: skip


def _principal(theta: FloatArray) -> FloatArray:
    """(k_major, k_minor, angle [deg]) of the stiffness of ``theta`` (`principal_stiffness`)."""
    return np.array(principal_stiffness(_sym(*theta[0:3])))


def _standard_errors(theta: FloatArray, jac: FloatArray, residual: FloatArray) -> FloatArray:
    """Standard errors of (k_major, k_minor, angle) from the Jacobian of the prediction errors
    (covariance s^2 (J^T J)^-1, s^2 the residual variance), by the delta method."""
    n, p = jac.shape
    s2 = float(residual @ residual) / max(n - p, 1)
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    grad = np.zeros((3, p))
    base = _principal(theta)
    for j in range(3):
        h = 1e-6 * max(abs(theta[j]), 1e-3)
        step = theta.copy()
        step[j] += h
        d = _principal(step) - base
        d[2] = (d[2] + 90.0) % 180.0 - 90.0
        grad[:, j] = d / h
    return np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", grad, cov, grad), 0.0))


def fit_series(
    rec: TestRecord,
    starts: Sequence[int],
    window_samples: int,
    theta0: FloatArray | None = None,
    tau0_s: float | Sequence[float] = TAU_STARTS_S,
) -> SeriesFit:
    """Fit the arm behind a grip with its motor noise (module docstring) to the windows
    [start, start + window_samples) of ``rec`` by prediction error.

    Starts from ``theta0`` (default: `initial_theta`, the linear fit on a grid of grips) with
    each delay in ``tau0_s`` (the cost has
    local minima in tau: a short delay with the whole stiffness behind it can mimic a late
    reflex) and keeps the least cost.
    """
    idx = window_indices(len(rec.q_m), starts, window_samples)
    taus = [float(tau0_s)] if isinstance(tau0_s, int | float) else [float(t) for t in tau0_s]
    lo, hi = _bounds()

    def residual(th: FloatArray) -> FloatArray:
        return prediction_error(rec, th, idx)

    fits = []
    for tau in taus:
        if theta0 is None:
            th = initial_theta(rec, idx, tau)
        else:
            th = np.asarray(theta0, dtype=float).copy()
            th[10] = tau
        th = np.clip(th, lo + 1e-9, hi - 1e-9)
        scale = np.abs(th) + np.array([1.0] * 6 + [0.1, 100.0, 1.0, 0.1, 0.01, 0.01, 0.1, 0.1, 0.1]
                                      + [10.0, 10.0, 1.0, 1.0])  # fmt: skip
        # lsmr, not the exact trust-region solver: its SVD of the tall Jacobian ran 0.4 s per
        # iteration with threaded BLAS on a loaded two-core machine
        from scipy.optimize import least_squares  # on first use, as _lfilter

        fit = least_squares(residual, th, bounds=(lo, hi), x_scale=scale, method="trf", tr_solver="lsmr")
        fits.append(fit)
    res = min(fits, key=lambda r: float(r.cost))
    th = res.x
    K, D, m, k_g, d_g, rho, tau = _unpack(th)
    se = _standard_errors(th, res.jac, res.fun)
    a = float(th[11])
    w, f = noise_force(rec, th, idx)
    g = 1.0 + float(th[12]) * np.linalg.norm(f, axis=1)
    z = w / g[:, None]
    F = rec.force_n[idx] - rec.force_n[0]
    return SeriesFit(
        K=K,
        D=D,
        mass_kg=m,
        grip_stiffness_n_per_m=k_g,
        grip_damping_ns_per_m=d_g,
        reflex_fraction=rho,
        tau_s=tau,
        noise_pole=a,
        noise_time_constant_s=rec.dt_s / max(1.0 - a, 1e-12),
        noise_slope_per_n=float(th[12]),
        noise_floor_n=float(np.std(z)),
        rms_residual_n=float(np.sqrt(np.mean(res.fun**2))) * rec.dt_s,
        rms_force_n=float(np.sqrt(np.mean(F**2))),
        k_major_se_n_per_m=float(se[0]),
        k_minor_se_n_per_m=float(se[1]),
        k_angle_se_deg=float(se[2]),
        theta=th.copy(),
    )


GRID_GRIP_STIFFNESS_N_PER_M = tuple(float(k) for k in np.geomspace(500.0, 20000.0, 9))
"""Grip stiffnesses the linear start (`initial_theta`) tries [N/m]."""
GRID_GRIP_DAMPING_NS_PER_M = tuple(float(d) for d in np.geomspace(5.0, 160.0, 7))
"""Grip dampings the linear start tries [N s/m]."""


def _linear_fit(
    rec: TestRecord, idx: IndexArray, k_g: float, d_g: float, lag: int, a: float
) -> tuple[FloatArray, float, FloatArray]:
    """Least squares of the hand's equation solved for its acceleration, linear in
    (1/m, K_I/m, K_R/m, D/m, b/m) for a given grip, delay (``lag`` samples) and noise pole:
    v'_k = (b - K_I x_k - K_R x_(k-lag) - D v_k + F_k + w_k) / m, both sides AR(1)-whitened with
    ``a``. Returns the coefficients (1/m, K_I (3: xx, xy, yy), K_R (3), D (3), b (2), the z
    couplings K_xz, K_yz, D_xz, D_yz; all but the first divided by m), the prediction-error
    cost (the residual times d_g + k_g dt, squared, summed) and the residual."""
    x, v = hand_motion(rec, k_g, d_g)
    x = x - rec.q_m[0]
    i = np.asarray(idx, dtype=int)

    def rows(k: IndexArray) -> tuple[FloatArray, FloatArray]:
        acc = (v[k + 1, :2] - v[k, :2]) / rec.dt_s
        xd = x[np.maximum(k - lag, 0)]
        F = rec.force_n[k]
        n = len(k)
        A = np.zeros((2 * n, 16))
        for ax in range(2):
            r = slice(ax * n, (ax + 1) * n)
            A[r, 0] = F[:, ax]
            for base, src in ((1, x[k]), (4, xd), (7, v[k])):
                # symmetric S with entries (xx, xy, yy): row x: xx*s_x + xy*s_y; row y: xy*s_x + yy*s_y
                A[r, base + ax] -= src[:, 0]
                A[r, base + ax + 1] -= src[:, 1]
            A[r, 10 + ax] = 1.0
            A[r, 12 + ax] = -x[k, 2]
            A[r, 14 + ax] = -v[k, 2]
        return A, np.concatenate([acc[:, 0], acc[:, 1]])

    A1, y1 = rows(i)
    A0, y0 = rows(i - 1)
    A, y = A1 - a * A0, y1 - a * y0
    # normal equations by einsum: a tall lstsq (LAPACK, threaded BLAS) ran 0.17 s per call on a
    # loaded two-core machine, against ~1 ms single-threaded
    coef = np.linalg.solve(np.einsum("ki,kj->ij", A, A) + 1e-12 * np.eye(16), np.einsum("ki,k->i", A, y))
    r = y - np.einsum("ki,i->k", A, coef)
    return coef, float(np.sum((r * (d_g + k_g * rec.dt_s)) ** 2)), r


START_EIGEN_FLOOR_N_PER_M = 20.0
"""Least eigenvalue of the start's K [N/m] (and a tenth of the largest): a start at k_minor ~ 0
sits where the Cholesky factor's gradient vanishes."""
START_EIGEN_FLOOR_NS_PER_M = 2.0
"""Least eigenvalue of the start's D [N s/m] (and a tenth of the largest)."""


def _interior(S: FloatArray, floor: float) -> FloatArray:
    """S symmetrised with its eigenvalues raised to max(floor, a tenth of the largest)."""
    w, V = np.linalg.eigh(0.5 * (S + S.T))
    return (V * np.maximum(w, max(floor, 0.1 * float(w.max())))) @ V.T


def initial_theta(rec: TestRecord, idx: IndexArray, tau_s: float, noise_pole: float = 0.95) -> FloatArray:
    """A start for `fit_series` at delay ``tau_s``: the grip (on the grid `GRID_GRIP_*`) whose
    linear fit (`_linear_fit`) has the least prediction error, its arm (K = K_I + K_R projected
    on positive semi-definite, rho = trace K_R / trace K, clipped to [0, 1]) and the AR(1)
    coefficient of its residual; the output error fit has local minima when its start is far
    from the grip (a start on a 3 kN/m grip went to 0.999 noise pole and 29 x K on a 5.5 kN/m one)."""
    lag = int(round(tau_s / rec.dt_s))
    best: tuple[float, float, float, FloatArray] | None = None
    for k_g in GRID_GRIP_STIFFNESS_N_PER_M:
        for d_g in GRID_GRIP_DAMPING_NS_PER_M:
            coef, cost, _ = _linear_fit(rec, idx, k_g, d_g, lag, noise_pole)
            if coef[0] > 0 and (best is None or cost < best[0]):
                best = (cost, k_g, d_g, coef)
    if best is None:
        return start_theta(tau0_s=tau_s)
    _, k_g, d_g, coef = best
    m = 1.0 / coef[0]
    sym = lambda c: np.array([[c[0], c[1]], [c[1], c[2]]]) * m  # noqa: E731
    KI, KR, D = sym(coef[1:4]), sym(coef[4:7]), sym(coef[7:10])
    K = _interior(KI + KR, START_EIGEN_FLOOR_N_PER_M)
    D = _interior(D, START_EIGEN_FLOOR_NS_PER_M)
    rho = float(np.clip(np.trace(KR) / np.trace(K), 0.0, 1.0)) if np.trace(KR + KI) > 0 else 0.3
    _, _, r = _linear_fit(rec, idx, k_g, d_g, lag, 0.0)
    n = len(r) // 2
    e = r.reshape(2, n)
    ar = float(np.sum(e[:, 1:] * e[:, :-1]) / max(float(np.sum(e[:, :-1] ** 2)), 1e-300))
    th = start_theta(K, D, float(np.clip(m, *MASS_BOUNDS_KG)), k_g, d_g, rho, tau_s,
                     float(np.clip(ar, 0.0, NOISE_POLE_BOUNDS[1])))  # fmt: skip
    th[13:19] = coef[10:16] * m
    return th
