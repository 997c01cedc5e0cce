"""Frame times: floor(duration*fps) + 1 frames, both ends included, durations that sum right."""

from fractions import Fraction

import numpy as np
import pytest

from animkit.errors import ExportError
from animkit.export import frame_count, frame_durations_ms, frame_times


def test_two_seconds_at_30_fps_is_61_frames_with_both_ends():
    times = frame_times(0.0, 2.0, 30)
    assert len(times) == 61
    assert times[0] == 0.0 and times[-1] == 2.0
    np.testing.assert_allclose(np.diff(times), 1 / 30, rtol=0, atol=1e-12)


def test_count_matches_exact_rational_arithmetic():
    # Oracle: the same formula in exact decimal fractions, where float noise cannot hide frames.
    rng = np.random.default_rng(7)
    for _ in range(300):
        cents = int(rng.integers(0, 1000))
        fps = int(rng.choice([1, 10, 12, 24, 25, 30, 48, 50, 60, 100]))
        exact = Fraction(cents, 100) * fps
        expected = exact.numerator // exact.denominator + 1
        assert frame_count(cents / 100, fps) == expected, (cents, fps)


@pytest.mark.parametrize("start,end,fps", [(0.5, 1.2, 30), (1.0, 1.0, 24), (-0.25, 0.75, 12)])
def test_times_start_at_start_and_step_by_one_frame(start, end, fps):
    times = frame_times(start, end, fps)
    exact = (Fraction(str(end)) - Fraction(str(start))) * fps
    assert len(times) == exact.numerator // exact.denominator + 1
    assert times[0] == start
    np.testing.assert_allclose(times, start + np.arange(len(times)) / fps, atol=1e-12)
    if exact.denominator == 1:
        assert times[-1] == end


def test_end_not_on_a_frame_is_not_passed():
    times = frame_times(0.0, 1.05, 10)  # 10.5 frames: the last one is at 1.0 s
    assert len(times) == 11 and times[-1] == pytest.approx(1.0)


@pytest.mark.parametrize("fps", [0, -1, float("nan"), float("inf"), "x"])
def test_bad_fps(fps):
    with pytest.raises(ExportError, match="fps"):
        frame_times(0.0, 1.0, fps)


def test_end_before_start():
    with pytest.raises(ExportError, match="before"):
        frame_times(1.0, 0.5, 30)


@pytest.mark.parametrize("fps,tick", [(30, 10), (30, 1), (24, 10), (7, 1), (29.97, 1), (60, 10)])
def test_durations_are_whole_ticks_and_sum_right(fps, tick):
    n = 97
    d = frame_durations_ms(n, fps, tick_ms=tick)
    assert d.shape == (n,) and np.all(d % tick == 0)
    assert np.all(np.abs(d - 1000 / fps) < tick + 1e-9)
    # The total is the exact length rounded to the nearest tick (no drift over many frames).
    assert abs(d.sum() - n * 1000 / fps) <= tick / 2 + 1e-9
    # Every prefix sum too: frame k starts within half a tick of k / fps.
    assert np.all(np.abs(np.cumsum(d) - np.arange(1, n + 1) * 1000 / fps) <= tick / 2 + 1e-9)


def test_gif_at_30_fps_alternates_30_and_40_ms():
    assert frame_durations_ms(3, 30, tick_ms=10).tolist() == [30, 40, 30]


def test_too_fast_for_the_container():
    with pytest.raises(ExportError, match="too fast"):
        frame_durations_ms(10, 250, tick_ms=10)
