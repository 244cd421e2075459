"""The compiled eigendecomposition behind the symmetric factor, against LAPACK."""

from __future__ import annotations

import numpy as np
import pytest

from pbsmc_robot.kernels import eigen, status


def _scratch(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two (n, n) scratch matrices of the Jacobi sweep."""
    return np.empty_like(V), np.empty_like(V)


def random_spd(rng: np.random.Generator, n: int, spread: float = 1e3) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return Q @ np.diag(np.geomspace(1.0, spread, n)) @ Q.T


@pytest.mark.parametrize("n", [1, 2, 6, 7, 9])
def test_jacobi_matches_lapack_from_cold_and_warm_starts(n: int, rng: np.random.Generator) -> None:
    M = random_spd(rng, n)
    for start in (np.zeros((n, n)), np.eye(n), np.linalg.qr(rng.normal(size=(n, n)))[0]):
        V = start.copy()
        w = np.empty(n)
        assert eigen.symmetric_eigen(M, V, w, *_scratch(V)) == status.STATUS_OK
        np.testing.assert_allclose(np.sort(w), np.linalg.eigvalsh(M), rtol=0, atol=1e-14 * n * np.abs(M).max())
        np.testing.assert_allclose(V @ np.diag(w) @ V.T, M, atol=1e-12 * np.abs(M).max())
        np.testing.assert_allclose(V.T @ V, np.eye(n), atol=1e-14 * n)


def test_jacobi_handles_repeated_eigenvalues_and_reads_only_the_upper_triangle(rng: np.random.Generator) -> None:
    M = np.diag([2.0, 2.0, 2.0, 5.0])
    lower_garbage = M + np.tril(rng.normal(size=(4, 4)), -1)
    V = np.zeros((4, 4))
    w = np.empty(4)
    assert eigen.symmetric_eigen(lower_garbage, V, w, *_scratch(V)) == status.STATUS_OK
    np.testing.assert_allclose(np.sort(w), [2, 2, 2, 5], rtol=1e-15)


def test_warm_start_does_not_drift_along_a_long_loop(rng: np.random.Generator) -> None:
    n = 7
    A = random_spd(rng, n)
    B = random_spd(rng, n)
    V = np.zeros((n, n))
    w = np.empty(n)
    for k in range(20000):
        s = 0.5 + 0.5 * np.sin(1e-3 * k)
        M = (1 - s) * A + s * B
        eigen.symmetric_eigen(M, V, w, *_scratch(V))
    np.testing.assert_allclose(V.T @ V, np.eye(n), atol=1e-13)
    np.testing.assert_allclose(V @ np.diag(w) @ V.T, M, atol=1e-12 * np.abs(M).max())


def test_not_positive_definite_or_nan_is_singular() -> None:
    V = np.zeros((2, 2))
    w = np.empty(2)
    assert eigen.symmetric_eigen(np.array([[1.0, 2.0], [2.0, 1.0]]), V, w, *_scratch(V)) == status.STATUS_SINGULAR
    assert eigen.symmetric_eigen(np.array([[1.0, np.nan], [0.0, 1.0]]), V, w, *_scratch(V)) == status.STATUS_SINGULAR
