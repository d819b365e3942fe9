"""Blocks of logged steps and their conversion to MCAP Message records, in numba.

A block is a (B, width) float64 array, one row per logged step, columns `Columns`. `RecordLayout`
holds the bytes of one row's messages (the Message record of every per-step topic, back to back,
from `study.logs.templates`) and where each number goes; `fill_records` writes a whole block's
records in one numba call. Per step, `append_row` copies the step's numbers into its row (one
numba call of about 1 us, where the dozen numpy slice assignments it replaces cost about 7 us).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from study.sim.recorder import COLUMNS, series_row

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
ByteArray = NDArray[np.uint8]

#: Message record header: opcode u8, length u64, channel u16, sequence u32, log time u64,
#: publish time u64 (31 bytes), then the CDR payload.
SEQUENCE_AT, LOG_TIME_AT, PUBLISH_TIME_AT, PAYLOAD_AT = 11, 15, 23, 31


class Columns:
    """Column layout of a block row for n joints (base frame, SI units).

    First the 22 columns of `study.sim.recorder.COLUMNS`, in their order: t_s | x (3) | v (3) |
    f_applied (3) | f_estimated (3) | dci | manipulability | damping (3) | mass (3) |
    vibration_index; then q (n) | dq (n) | tau (n) | R (9, row-major) | w (3) | hand_target (3) |
    sigma | stiffness (9, row-major) | reference (3); then 4 scratch columns for the tool
    quaternion (x, y, z, w) that `fill_records` computes from R. (The recorder of a streamed
    trial, `study.logs.stream.StreamingRecorder`, keeps its rows in this layout, so its first 22
    columns are its time series and its rows go to the writer without a copy per column.)
    """

    WIDTHS = (
        ("t_s", 1),
        ("x", 3),
        ("v", 3),
        ("f_applied", 3),
        ("f_estimated", 3),
        ("dci", 1),
        ("manipulability", 1),
        ("damping", 3),
        ("mass", 3),
        ("vibration_index", 1),
        ("q", -1),
        ("dq", -1),
        ("tau", -1),
        ("R", 9),
        ("w", 3),
        ("hand_target", 3),
        ("sigma", 1),
        ("stiffness", 9),
        ("reference", 3),
        ("quaternion", 4),
    )

    def __init__(self, n: int) -> None:
        self.n = n
        self.slices: dict[str, slice] = {}
        at = 0
        for name, width in self.WIDTHS:
            w = n if width < 0 else width
            self.slices[name] = slice(at, at + w)
            at += w
        self.width = at

    def index(self, *names: str) -> list[int]:
        """Column indices of the named fields, in order."""
        return [i for name in names for i in range(self.slices[name].start, self.slices[name].stop)]


#: Leading columns of a block row that are the recorder's time series (`Columns`).
SERIES_COLUMNS = len(COLUMNS)


@njit(cache=True)
def append_row(
    block: FloatArray,
    k: int,
    t: float,
    q: FloatArray,
    dq: FloatArray,
    tau: FloatArray,
    x: FloatArray,
    R: FloatArray,
    v: FloatArray,
    w: FloatArray,
    f: FloatArray,
    f_hat: FloatArray,
    damping: FloatArray,
    mass: FloatArray,
    dci: float,
    manipulability: float,
    vibration: float,
    hand: FloatArray,
    sigma: float,
    K: FloatArray,
    reference: FloatArray,
) -> None:
    """Row k of the block (`Columns`) from one step's numbers (R and K are (3, 3)): the
    recorder's series and joints (`study.sim.recorder.series_row`), then the rest."""
    row = block[k]
    n = q.shape[0]
    c = SERIES_COLUMNS
    series_row(
        block, block[:, c : c + n], block[:, c + n : c + 2 * n], block[:, c + 2 * n : c + 3 * n], k, t, x, v,
        f, f_hat, dci, manipulability, damping, mass, vibration, q, dq, tau,
    )  # fmt: skip
    a = c + 3 * n
    for i in range(3):
        row[a + 9 + i] = w[i]
        row[a + 12 + i] = hand[i]
        row[a + 25 + i] = reference[i]
        for j in range(3):
            row[a + 3 * i + j] = R[i, j]
            row[a + 16 + 3 * i + j] = K[i, j]
    row[a + 15] = sigma


@njit(cache=True)
def quaternion_xyzw(R: FloatArray, out: FloatArray) -> None:
    """Unit quaternion (x, y, z, w), w >= 0, of a row-major rotation matrix R (9,) (Shepperd:
    the largest of |w|, |x|, |y|, |z| from the diagonal, the others from off-diagonal terms)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]
    tr = r00 + r11 + r22
    if not (tr == tr and r00 == r00 and r11 == r11 and r22 == r22):
        out[:] = np.nan
        return
    if tr >= r00 and tr >= r11 and tr >= r22:
        s = 2.0 * np.sqrt(1.0 + tr)
        x, y, z, w = (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s
    elif r00 >= r11 and r00 >= r22:
        s = 2.0 * np.sqrt(1.0 + r00 - r11 - r22)
        x, y, z, w = 0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s
    elif r11 >= r22:
        s = 2.0 * np.sqrt(1.0 + r11 - r00 - r22)
        x, y, z, w = (r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s
    else:
        s = 2.0 * np.sqrt(1.0 + r22 - r00 - r11)
        x, y, z, w = (r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s
    sign = -1.0 if w < 0 else 1.0
    out[0], out[1], out[2], out[3] = sign * x, sign * y, sign * z, sign * w


@njit(cache=True)
def fill_records(
    block: FloatArray,
    B: int,
    r_col: int,
    q_col: int,
    row_template: ByteArray,
    float_pos: IntArray,
    float_src: IntArray,
    record_at: IntArray,
    stamp_at: IntArray,
    seq0: IntArray,
    out: ByteArray,
) -> None:
    """The Message records of rows 0..B-1 of ``block`` into ``out`` (B, row bytes).

    Args:
        block: The block; columns ``q_col..q_col+3`` receive the tool quaternion of R (at r_col).
        row_template: One row's records with every number zero.
        float_pos, float_src: Byte position in the row and source column of each float64 slot.
        record_at: Start of each topic's record in the row.
        stamp_at: Byte position of each topic's ``header.stamp.sec`` (nanosec follows at + 4).
        seq0: Sequence number of each topic's first message in the block.
    """
    f8 = np.empty(1, dtype=np.float64)
    f8b = f8.view(np.uint8)
    u8 = np.empty(1, dtype=np.uint64)
    u8b = u8.view(np.uint8)
    st = np.empty(2, dtype=np.uint32)  # header.stamp (sec, nanosec)
    stb = st.view(np.uint8)
    sq = np.empty(1, dtype=np.uint32)
    sqb = sq.view(np.uint8)
    for r in range(B):
        row = block[r]
        quaternion_xyzw(row[r_col : r_col + 9], row[q_col : q_col + 4])
        t = row[0] * 1e9
        t_ns = np.int64(np.round(t)) if t > 0.0 else np.int64(0)
        o = out[r]
        o[:] = row_template
        for s in range(float_pos.shape[0]):
            f8[0] = row[float_src[s]]
            p = float_pos[s]
            for b in range(8):
                o[p + b] = f8b[b]
        u8[0] = t_ns
        st[0] = t_ns // 1_000_000_000
        st[1] = t_ns % 1_000_000_000
        for k in range(record_at.shape[0]):
            a = record_at[k]
            for b in range(8):
                o[a + LOG_TIME_AT + b] = u8b[b]
                o[a + PUBLISH_TIME_AT + b] = u8b[b]
                o[stamp_at[k] + b] = stb[b]
            sq[0] = seq0[k] + r
            for b in range(4):
                o[a + SEQUENCE_AT + b] = sqb[b]


def rotation_to_quaternion(R: FloatArray) -> FloatArray:
    """Quaternions (x, y, z, w), w >= 0, of rotation matrices (B, 3, 3) (NaN rows give NaN)."""
    R = np.ascontiguousarray(R, dtype=np.float64).reshape(-1, 9)
    out = np.empty((len(R), 4))
    for i in range(len(R)):
        quaternion_xyzw(R[i], out[i])
    return out
