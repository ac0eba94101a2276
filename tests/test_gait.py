"""Tests for aafo_bench.gait against independent references (finite differences, raw data)."""

import csv
from pathlib import Path

import numpy as np
import pytest

from aafo_bench.gait import (
    PAPER_ANGLE_RANGE_RAD,
    PAPER_GAIT_PERIOD_S,
    PAPER_PEAK_MOMENT_NM_PER_KG,
    FourierSeries,
    GaitReference,
)

DATA = Path(__file__).resolve().parents[1] / "aafo_bench" / "data"


def read_columns(name):
    """The CSV's columns read with the csv module, independently of aafo_bench.gait."""
    with open(DATA / name, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}


@pytest.fixture(scope="module")
def ref():
    return GaitReference.winter()


@pytest.fixture(scope="module")
def times():
    return np.random.default_rng(1).uniform(-2.0, 5.0, 200)


def test_fourier_value_matches_explicit_sum():
    series = FourierSeries(0.3, np.array([0.5, -0.2, 0.1]), np.array([0.05, 0.4, -0.3]))
    phase = 0.137
    expected = 0.3 + sum(
        a * np.cos(2 * np.pi * k * phase) + b * np.sin(2 * np.pi * k * phase)
        for k, (a, b) in enumerate(zip(series.a, series.b, strict=True), start=1)
    )
    assert series.value(phase) == pytest.approx(expected, abs=1e-14)


def test_fit_recovers_synthetic_coefficients():
    rng = np.random.default_rng(7)
    harmonics = 6
    a0, a, b = rng.normal(), rng.normal(size=harmonics), rng.normal(size=harmonics)
    phase = rng.uniform(0.0, 1.0, 40)  # irregular samples over one cycle
    k = np.arange(1, harmonics + 1)
    values = a0 + np.cos(2 * np.pi * np.outer(phase, k)) @ a
    values += np.sin(2 * np.pi * np.outer(phase, k)) @ b
    fitted = FourierSeries.fit(phase, values, harmonics)
    assert fitted.a0 == pytest.approx(a0, abs=1e-10)
    np.testing.assert_allclose(fitted.a, a, rtol=0, atol=1e-10)
    np.testing.assert_allclose(fitted.b, b, rtol=0, atol=1e-10)


def test_fit_needs_enough_samples():
    with pytest.raises(ValueError):
        FourierSeries.fit(np.linspace(0, 1, 10, endpoint=False), np.zeros(10), 5)


def test_scalar_and_array_inputs(ref):
    assert np.ndim(ref.angle(0.3)) == 0
    assert ref.angle(0.3) == pytest.approx(ref.angle(np.array([0.3]))[0], abs=1e-15)
    assert ref.velocity(np.zeros((2, 3))).shape == (2, 3)
    assert ref.moment_per_kg(1) == pytest.approx(ref.moment_per_kg(1.0), abs=1e-15)


def test_velocity_and_acceleration_match_finite_differences(ref, times):
    h = 1e-5  # [s]; truncation ~h^2 * jerk / 6 < 1e-7, rounding ~1e-11
    fd_vel = (ref.angle(times + h) - ref.angle(times - h)) / (2 * h)
    fd_acc = (ref.velocity(times + h) - ref.velocity(times - h)) / (2 * h)
    fd2_acc = (ref.angle(times + h) - 2 * ref.angle(times) + ref.angle(times - h)) / h**2
    np.testing.assert_allclose(ref.velocity(times), fd_vel, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ref.acceleration(times), fd_acc, rtol=0, atol=1e-4)
    np.testing.assert_allclose(ref.acceleration(times), fd2_acc, rtol=0, atol=1e-2)


def test_fit_reproduces_raw_frames(ref):
    raw = read_columns("winter_ankle_gait_raw_frames.csv")
    t = raw["percent_cycle"] / 100.0 * ref.period_s
    angle_err = ref.angle(t) - raw["angle_rad"]
    moment_err = ref.moment_per_kg(t) - raw["moment_nm_per_kg"]
    # Measured with 10 harmonics: angle RMS 2.52e-3 rad, max 12.8e-3 rad (at heel contact,
    # where Winter's 0 % and 100 % frames differ by 24.4e-3 rad); away from heel contact
    # max 6.1e-3 rad. Moment RMS 0.0169, max 0.060 N m/kg (heel-strike noise, 3-4 %).
    assert np.sqrt(np.mean(angle_err**2)) < 3.0e-3
    assert np.max(np.abs(angle_err)) < 14e-3
    assert np.max(np.abs(angle_err[1:-1])) < 7e-3
    assert np.sqrt(np.mean(moment_err**2)) < 0.020
    assert np.max(np.abs(moment_err)) < 0.065
    report = ref.fit_report()
    assert report["harmonics"] == 10
    assert report["angle_rms_rad"] == pytest.approx(np.sqrt(np.mean(angle_err**2)), rel=1e-9)
    assert report["moment_max_nm_per_kg"] == pytest.approx(np.max(np.abs(moment_err)), rel=1e-9)
    res = read_columns("winter_ankle_gait_1pct.csv")
    res_err = ref.angle(res["percent_cycle"] / 100.0 * ref.period_s) - res["angle_rad"]
    assert report["resampled_angle_max_rad"] == pytest.approx(np.max(np.abs(res_err)), rel=1e-9)


def test_periodicity(ref, times):
    for method in (ref.angle, ref.velocity, ref.acceleration, ref.moment_per_kg):
        np.testing.assert_allclose(method(times + ref.period_s), method(times), atol=1e-9)
        np.testing.assert_allclose(method(times + 7 * ref.period_s), method(times), atol=1e-9)


def dense_extrema(values_of_t, period_s):
    t = np.linspace(0.0, period_s, 400_001)  # grid error < 1e-9 for these curves
    v = values_of_t(t)
    return v.min(), v.max()


def test_scaling_to_paper_values():
    unscaled = GaitReference.winter()
    scaled = GaitReference.winter(
        angle_range_rad=PAPER_ANGLE_RANGE_RAD, peak_moment_nm_per_kg=PAPER_PEAK_MOMENT_NM_PER_KG
    )
    lo, hi = dense_extrema(scaled.angle, scaled.period_s)
    assert hi - lo == pytest.approx(0.57, abs=1e-6)
    assert dense_extrema(scaled.moment_per_kg, scaled.period_s)[1] == pytest.approx(1.35, abs=1e-6)
    # Scaling is about zero: the ratio to the unscaled curve is one constant.
    t = np.linspace(0.0, 1.1, 50)
    ratio = scaled.angle(t) / unscaled.angle(t)
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-12)
    u_lo, u_hi = dense_extrema(unscaled.angle, unscaled.period_s)
    report = scaled.fit_report()
    assert report["scale_angle"] == pytest.approx(0.57 / (u_hi - u_lo), rel=1e-6)
    # The errors reported are those of the unscaled fit.
    assert report["angle_rms_rad"] == unscaled.fit_report()["angle_rms_rad"]
    assert unscaled.fit_report()["scale_angle"] == 1.0


def test_period_stretches_time(times):
    short = GaitReference.winter(period_s=PAPER_GAIT_PERIOD_S)
    long = GaitReference.winter(period_s=2 * PAPER_GAIT_PERIOD_S)
    np.testing.assert_allclose(long.angle(2 * times), short.angle(times), atol=1e-12)
    np.testing.assert_allclose(long.velocity(2 * times), short.velocity(times) / 2, atol=1e-12)
    np.testing.assert_allclose(
        long.acceleration(2 * times), short.acceleration(times) / 4, atol=1e-10
    )
    np.testing.assert_allclose(
        long.moment_per_kg(2 * times), short.moment_per_kg(times), atol=1e-12
    )


def test_data_conventions(ref):
    """Signs follow Winter: plantarflexion after toe-off (negative), plantarflexor peak."""
    t = np.linspace(0.0, ref.period_s, 1001)
    assert ref.angle(t).min() < -0.3  # about -20 deg plantarflexion at 62 % of the cycle
    assert 1.5 < ref.moment_per_kg(t).max() < 1.7  # Winter's peak 1.584 N m/kg
