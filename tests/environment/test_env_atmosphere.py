"""Exponential atmosphere (Vallado Table 8-4)."""

import numpy as np

from adcs.environment.atmosphere import EXPONENTIAL_TABLE, exponential_density


def test_table_values_at_base_heights_and_continuity():
    h0 = EXPONENTIAL_TABLE[:, 0] * 1e3
    np.testing.assert_allclose(exponential_density(h0), EXPONENTIAL_TABLE[:, 1], rtol=1e-12)
    # Vallado Table 8-4 at 600 km: 1.454e-13 kg/m^3, scale height 71.835 km.
    np.testing.assert_allclose(exponential_density(671.835e3), 1.454e-13 / np.e, rtol=1e-12)
    # Just below each band boundary the lower band's exponential lands within ~15 % of the next base.
    below = exponential_density(h0[1:] - 1e-3)
    assert np.all(np.abs(below / EXPONENTIAL_TABLE[1:, 1] - 1.0) < 0.2)


def test_monotonic_decrease():
    h = np.linspace(0.0, 1200e3, 5000)
    assert np.all(np.diff(exponential_density(h)) < 0.0)
