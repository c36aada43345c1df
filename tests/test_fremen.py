import numpy as np
import pytest

from landmarks.masks import fremen

DAY = 86400.0


def test_candidates_follow_longest_and_shortest_period():
    omegas = fremen.candidate_omegas(DAY, 3600.0)
    assert len(omegas) == 25  # floor(24) + 1
    assert np.allclose(2 * np.pi / omegas[:3], [DAY, DAY / 2, DAY / 3])


def test_recovers_planted_period_amplitude_and_phase():
    # 12 h cosine sampled every 30 min over 3 days (whole periods): exact Fourier coefficients.
    t = 1.7e9 + np.arange(0, 3 * DAY, 1800.0)
    omega, amp, phase = 2 * np.pi / 43200, 0.3, 1.1
    v = 0.5 + amp * np.cos(omega * t - phase)
    model = fremen.fit(t, v, DAY, 3600.0, order=2)
    assert model.gamma_0[0] == pytest.approx(0.5)
    assert model.periods[0, 0] == pytest.approx(43200)
    assert model.amplitudes[0, 0] == pytest.approx(amp / 2)  # |gamma| is half the cosine's amplitude
    assert model.phases[0, 0] == pytest.approx(phase)
    assert model.amplitudes[0, 1] == pytest.approx(0, abs=1e-9)
    assert np.allclose(fremen.predict(model, t)[0], v)


def test_two_components_strongest_first():
    t = np.arange(0, 2 * DAY, 900.0)
    v = 0.5 + 0.1 * np.cos(2 * np.pi * t / DAY) + 0.3 * np.cos(2 * np.pi * t / 21600)
    model = fremen.fit(t, v, DAY, 3600.0)
    assert np.allclose(model.periods[0], [21600, DAY])
    assert np.allclose(model.amplitudes[0], [0.15, 0.05])


def test_vectorised_fit_equals_one_series_at_a_time():
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 5 * DAY, 40))
    v = rng.random((6, 40)) > 0.5
    many = fremen.fit(t, v, DAY, 7200.0)
    for i in range(6):
        one = fremen.fit(t, v[i], DAY, 7200.0)
        assert np.allclose(one.amplitudes[0], many.amplitudes[i])
        assert np.allclose(one.omegas[0], many.omegas[i])
    assert fremen.predict(many, t).shape == (6, 40)


def test_prediction_is_clipped_to_probabilities():
    t = np.arange(0, DAY, 600.0)
    v = (np.cos(2 * np.pi * t / 43200) > 0).astype(float)  # square wave: its partial sum overshoots
    p = fremen.predict(fremen.fit(t, v, DAY, 3600.0), t)
    assert p.min() >= 0 and p.max() <= 1


def test_constant_series_selects_longest_periods_deterministically():
    model = fremen.fit(np.arange(10) * 5000.0, np.ones(10), DAY, 3600.0)
    assert np.allclose(model.amplitudes, 0)
    assert np.allclose(model.periods[0], [DAY, DAY / 2])


def test_parameter_table_columns():
    model = fremen.fit(np.arange(20) * 3000.0, np.random.default_rng(1).random((3, 20)), DAY, 3600.0)
    table = fremen.parameter_table(model)
    assert list(table.columns) == [
        "gamma_0", "amplitude_1", "phase_1", "period_1", "amplitude_2", "phase_2", "period_2"
    ]
    assert len(table) == 3


def test_bad_input():
    with pytest.raises(ValueError):
        fremen.fit(np.arange(5.0), np.ones(4))
    with pytest.raises(ValueError):
        fremen.candidate_omegas(3600.0, DAY)
    with pytest.raises(ValueError):
        fremen.fit(np.arange(5.0), np.ones(5), DAY, DAY, order=3)  # only 2 candidates
