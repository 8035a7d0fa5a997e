"""The shared splat: every sample's energy shared out once, by the area its cell covers."""

import numpy as np
import pytest

from stages.optics.splat import splat_samples


def _reference(energy, t, s, ht, hs, shape):
    """Brute force: the overlap of each sample's rectangle with every pixel cell."""
    h, w = shape
    out = np.zeros(shape)
    it, js = np.arange(h), np.arange(w)
    for e, a, b, x, y in zip(energy, t, s, ht, hs):
        x, y = min(max(x, 1e-9), 0.5), min(max(y, 1e-9), 0.5)
        wt = np.clip(np.minimum(it + 0.5, a + x) - np.maximum(it - 0.5, a - x), 0, None) / (2 * x)
        ws = np.clip(np.minimum(js + 0.5, b + y) - np.maximum(js - 0.5, b - y), 0, None) / (2 * y)
        out += e * np.outer(wt, ws)
    return out


def test_shares_are_the_covered_areas_and_add_up_to_one():
    rng = np.random.default_rng(1)
    n, shape = 400, (9, 11)
    t, s = rng.uniform(-1.5, 9.5, n), rng.uniform(-1.5, 11.5, n)
    ht, hs = rng.uniform(0.01, 0.7, n), rng.uniform(0.01, 0.7, n)      # some beyond 1/2: clipped
    e = rng.uniform(0.1, 2.0, n)
    got = splat_samples(e, t, s, shape, half_widths=(ht, hs))
    assert np.allclose(got, _reference(e, t, s, ht, hs, shape), rtol=1e-12, atol=1e-12)
    inside = (t - np.minimum(ht, 0.5) > -0.5) & (t + np.minimum(ht, 0.5) < 8.5) \
        & (s - np.minimum(hs, 0.5) > -0.5) & (s + np.minimum(hs, 0.5) < 10.5)
    one = splat_samples(e[inside], t[inside], s[inside], shape, half_widths=(ht[inside], hs[inside]))
    assert one.sum() == pytest.approx(e[inside].sum(), rel=1e-12)   # nothing lost, nothing doubled


def test_default_is_the_bilinear_split_and_nan_samples_are_skipped():
    t = np.array([2.25, np.nan, 0.0])
    s = np.array([3.5, 1.0, 0.0])
    got = splat_samples(np.array([1.0, 5.0, 2.0]), t, s, (4, 5))
    want = np.zeros((4, 5))
    want[2, 3] = want[2, 4] = 0.75 * 0.5
    want[3, 3] = want[3, 4] = 0.25 * 0.5
    want[0, 0] = 2.0
    assert np.allclose(got, want, atol=1e-15)
