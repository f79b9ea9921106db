"""njit_cached: a kernel numba cannot cache is compiled without the cache, with a warning."""

import warnings

import pytest

from anymal_sim.compiled import njit_cached


def test_kernel_numba_cannot_cache_still_compiles_with_a_warning():
    # Source without a file: numba finds no cache location, as for a read-only install run by
    # another user without a writable $HOME ("no locator available").
    namespace: dict = {}
    exec(compile("def add_one(x):\n    return x + 1\n", "<no file>", "exec"), namespace)
    with pytest.warns(RuntimeWarning, match="NUMBA_CACHE_DIR"):
        add_one = njit_cached()(namespace["add_one"])
    assert add_one(41) == 42


def test_kernel_with_a_cache_location_is_cached_silently():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        square = njit_cached()(_square)
    assert square(3.0) == 9.0
    assert square._cache.cache_path  # numba found a place for the cache


def _square(x):  # noqa: ANN001, ANN202
    return x * x
