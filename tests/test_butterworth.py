"""The numpy Butterworth high-pass of the safety monitor against scipy.signal (the reference)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, sosfilt, sosfilt_zi

from study.control import butterworth as bw


@pytest.mark.parametrize("order", [2, 4, 6])
def test_sections_and_initial_state_equal_scipy_to_the_last_bit(order: int) -> None:
    rng = np.random.default_rng(13)
    cutoffs = [*rng.uniform(1e-4, 0.999, 60), 0.002, 0.004, 0.02, 0.5, 1e-6, 1.0 - 1e-9]
    for wn in cutoffs:
        ref = butter(order, wn, btype="highpass", output="sos")
        got = bw.butter_highpass_sos(order, wn)
        assert np.array_equal(got, ref), (order, wn)
        assert np.array_equal(bw.sosfilt_zi(got), sosfilt_zi(ref)), (order, wn)


def test_the_monitor_band_filters_a_signal_as_scipy_does() -> None:
    """2 Hz high-pass at 1 kHz (the safety band): the step-started response of a ramp plus a
    sine equals scipy's sosfilt from sosfilt_zi, and a constant input gives zero output."""
    sos = bw.butter_highpass_sos(4, 2.0 / 500.0)
    t = np.arange(2000) * 1e-3
    x = 0.3 + 0.1 * t + 0.05 * np.sin(2 * np.pi * 8.0 * t)
    ref, _ = sosfilt(butter(4, 2.0 / 500.0, btype="highpass", output="sos"), x, zi=sosfilt_zi(sos) * x[0])
    got, _ = sosfilt(sos, x, zi=bw.sosfilt_zi(sos) * x[0])
    assert np.array_equal(got, ref)
    flat, _ = sosfilt(sos, np.full(500, 1.7), zi=bw.sosfilt_zi(sos) * 1.7)
    assert np.max(np.abs(flat)) < 1e-12


@pytest.mark.parametrize(("order", "wn"), [(3, 0.1), (0, 0.1), (2.5, 0.1), (4, 0.0), (4, 1.0), (4, -0.1)])
def test_bad_order_or_cutoff_is_refused(order: float, wn: float) -> None:
    with pytest.raises(ValueError, match="order|cut-off"):
        bw.butter_highpass_sos(order, wn)  # type: ignore[arg-type]


def test_just_inside_the_cutoff_range_is_accepted() -> None:
    for wn in (1e-9, 1.0 - 1e-9):
        got = bw.butter_highpass_sos(4, wn)
        assert np.array_equal(got, butter(4, wn, btype="highpass", output="sos"))
