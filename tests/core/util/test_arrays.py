"""Array helpers (core.util.arrays) against NumPy: what the fast paths must give."""
import numpy as np

from radiosity_addon.core.util.arrays import row_ids, unique_inverse


def test_row_ids_number_rows_as_unique_does():
    rng = np.random.default_rng(0)
    a = rng.integers(-3, 4, size=(5000, 4))
    expected = np.unique(a, axis=0, return_inverse=True)[1].ravel()
    assert np.array_equal(row_ids(*a.T), expected)
    # columns of different dtypes: the same rows share an id, different rows never do
    ids = row_ids(a[:, 0], a[:, 1].astype(np.float64), a[:, 2] > 0)
    key = np.unique(np.column_stack([a[:, 0], a[:, 1], a[:, 2] > 0]), axis=0, return_inverse=True)[1].ravel()
    assert np.array_equal(ids, key)


def test_unique_inverse_is_numpys_unique():
    rng = np.random.default_rng(5)
    for key in (rng.integers(0, 50_000, 1_500_000),                 # many repeats across the median
                np.full(1_200_000, 7), rng.integers(0, 2 ** 40, 1_100_000)):
        uk, inv = unique_inverse(key)
        want_uk, want_inv = np.unique(key, return_inverse=True)
        assert np.array_equal(uk, want_uk) and np.array_equal(inv, want_inv.ravel())
