"""In-memory time series of a trial, preallocated so recording costs little per step."""

from __future__ import annotations

import numpy as np
import pandas as pd
from numba import njit
from numpy.typing import NDArray

from study.control.controller import ControlOutput

FloatArray = NDArray[np.float64]

#: Columns of a trial time series (tool point in the base frame, SI units).
COLUMNS = (
    "t_s",
    "x_m", "y_m", "z_m",
    "vx_m_s", "vy_m_s", "vz_m_s",
    "fx_n", "fy_n", "fz_n",
    "fx_hat_n", "fy_hat_n", "fz_hat_n",
    "dci", "manipulability",
    "dx_ns_per_m", "dy_ns_per_m", "dz_ns_per_m",
    "mx_kg", "my_kg", "mz_kg",
    "vibration_index",
)  # fmt: skip


class Recorder:
    """Fixed-capacity recorder of the tool state, forces and controller quantities per step."""

    def __init__(self, capacity: int, n_joints: int) -> None:
        self.data = np.full((capacity, len(COLUMNS)), np.nan)
        self.q = np.full((capacity, n_joints), np.nan)
        self.dq = np.full((capacity, n_joints), np.nan)
        self.tau = np.full((capacity, n_joints), np.nan)
        self.count = 0

    def append(
        self,
        t_s: float,
        x: FloatArray,
        v: FloatArray,
        f_applied: FloatArray,
        out: ControlOutput,
        vibration_index: float,
        q: FloatArray,
        dq: FloatArray,
        command: FloatArray,
    ) -> None:
        k = self.count
        if k >= self.data.shape[0]:
            return
        series_row(
            self.data, self.q, self.dq, self.tau, k, t_s, x, v, f_applied, out.force_estimate_n,
            out.dci, out.manipulability, out.damping_ns_per_m, out.mass_kg, vibration_index, q, dq,
            command,
        )  # fmt: skip
        self.count = k + 1

    def frame(self) -> pd.DataFrame:
        """The recorded rows as a DataFrame with the `COLUMNS` names."""
        return pd.DataFrame(self.data[: self.count], columns=list(COLUMNS))

    def column(self, name: str) -> FloatArray:
        return self.data[: self.count, COLUMNS.index(name)]


@njit(cache=True)
def series_row(
    data: FloatArray, q_log: FloatArray, dq_log: FloatArray, tau_log: FloatArray, k: int,
    t_s: float, x: FloatArray, v: FloatArray, f: FloatArray, f_hat: FloatArray, dci: float,
    manipulability: float, damping: FloatArray, mass: FloatArray, vibration: float,
    q: FloatArray, dq: FloatArray, tau: FloatArray,
) -> None:  # fmt: skip
    """Row k of `COLUMNS` (the first ``len(COLUMNS)`` entries of ``data[k]``) and of the joint
    logs, in place (the dozen numpy slice assignments this replaces cost a few microseconds per
    step). The trial log's block rows begin with the same columns (`study.logs.blocks.append_row`)."""
    row = data[k]
    row[0] = t_s
    for i in range(3):
        row[1 + i] = x[i]
        row[4 + i] = v[i]
        row[7 + i] = f[i]
        row[10 + i] = f_hat[i]
        row[15 + i] = damping[i]
        row[18 + i] = mass[i]
    row[13] = dci
    row[14] = manipulability
    row[21] = vibration
    q_log[k] = q
    dq_log[k] = dq
    tau_log[k] = tau
