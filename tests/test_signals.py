import numpy as np
import pytest

from flexlab.signals import Pulse, SquareWave, StepInput, sample_times


def test_square_wave_levels_and_steps():
    w = SquareWave(amplitude=np.radians(30), frequency_Hz=0.33)
    t = np.array([0.0, 1.0, 1.6, 3.1])
    np.testing.assert_allclose(w(t), np.radians([30, 30, -30, 30]))
    steps = w.steps(6.1)
    assert [round(s.time_s, 4) for s in steps] == [0.0, 1.5152, 3.0303, 4.5455, 6.0606]
    assert steps[0].initial == 0.0 and steps[1].initial == pytest.approx(np.radians(30))


def test_rate_limiter_slope():
    w = SquareWave(amplitude=1.0, frequency_Hz=0.5, rate_limit_per_s=5.0)
    t = sample_times(2.0, 1e-3)
    y = w(t)
    slope = np.diff(y) / 1e-3
    assert slope.max() == pytest.approx(5.0, rel=1e-9)
    assert slope.min() == pytest.approx(-5.0, rel=1e-9)
    # from rest to +1 at 5/s takes 0.2 s; from +1 to -1 takes 0.4 s
    assert y[int(0.2 / 1e-3)] == pytest.approx(1.0)
    # the limiter moves already at the switching sample: one sample ahead of the ideal ramp
    assert y[int(1.2 / 1e-3)] == pytest.approx(-5.0 * 1e-3, abs=1e-12)


def test_step_and_pulse():
    t = sample_times(1.0, 0.1)
    np.testing.assert_array_equal(StepInput(2.0, start_s=0.5)(t), [0] * 5 + [2] * 5)
    np.testing.assert_array_equal(Pulse(3.0, start_s=0.2, width_s=0.3)(t),
                                  [0, 0, 3, 3, 3, 0, 0, 0, 0, 0])


def test_bad_signal_options():
    with pytest.raises(ValueError, match="square wave frequency must be positive; got 0"):
        SquareWave(amplitude=1, frequency_Hz=0)
    with pytest.raises(ValueError, match="pulse width must be positive"):
        Pulse(1.0, width_s=0)


def test_workbook_slew_on_the_unit_wave():
    # seed 003: slew 100 /s on the +-1 wave, then the amplitude gain: 3000 deg/s at 30 deg
    from flexlab.signals import measured_slew_per_s, workbook_square_wave

    t = sample_times(6.0, 1e-3)
    for amplitude_deg, rate_deg_s in ((30.0, 3000.0), (20.0, 2000.0)):
        w = workbook_square_wave(np.radians(amplitude_deg))
        y = np.degrees(w(t))
        assert measured_slew_per_s(t, y) == pytest.approx(rate_deg_s, rel=1e-9)
        # +A -> -A takes 2 / 100 s = 20 ms whatever the amplitude (one step per sample)
        k = int(np.nonzero(t >= w.steps(6.0)[1].time_s)[0][0])
        per_sample = rate_deg_s * 1e-3
        assert y[k - 1] == pytest.approx(amplitude_deg)
        assert y[k] == pytest.approx(amplitude_deg - per_sample)
        assert y[k + 9] == pytest.approx(amplitude_deg - 10 * per_sample, abs=1e-9)
        assert y[k + 19] == pytest.approx(-amplitude_deg)
        assert np.degrees(w.output_rate_per_s) == pytest.approx(rate_deg_s)
    # the same limit stated on the output gives the same samples
    same = SquareWave(amplitude=np.radians(30), frequency_Hz=0.33,
                      rate_limit_per_s=100 * np.radians(30))
    np.testing.assert_allclose(same(t), workbook_square_wave(np.radians(30))(t), atol=1e-12)


def test_plain_square_wave_and_bad_slews():
    from flexlab.signals import workbook_square_wave

    w = workbook_square_wave(0.5, slew_per_s=None)
    assert w.output_rate_per_s is None and w.describe()["slew_per_s_on_unit_wave"] is None
    np.testing.assert_array_equal(w(np.array([0.0, 1.6])), [0.5, -0.5])
    with pytest.raises(ValueError, match="slew must be positive"):
        SquareWave(amplitude=1, frequency_Hz=1, slew_per_s=0)
    with pytest.raises(ValueError, match="not both"):
        SquareWave(amplitude=1, frequency_Hz=1, slew_per_s=100, rate_limit_per_s=5)
    with pytest.raises(ValueError, match="non-zero amplitude"):
        SquareWave(amplitude=0, frequency_Hz=1, slew_per_s=100)


def test_measured_slew_needs_matching_signals():
    from flexlab.signals import measured_slew_per_s

    with pytest.raises(ValueError, match="same length"):
        measured_slew_per_s([0, 1], [0, 1, 2])
    with pytest.raises(ValueError, match="increase strictly"):
        measured_slew_per_s([0, 0], [0, 1])
