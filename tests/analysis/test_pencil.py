"""The quadratic pencil at an exactly singular T or K: handled, and silent (no LinAlgWarning)."""

import warnings

import numpy as np
import pytest

from nhfmu.analysis.pencil import QuadraticPencil


def test_refine_at_an_exact_eigenvalue_is_silent():
    """T(i) = diag(0, 3) is exactly singular, as T is where Newton lands on an eigenvalue to
    the last bit (``nhfmu figures`` printed scipy's 'Diagonal number 2 is exactly zero')."""
    pencil = QuadraticPencil(np.eye(2), np.zeros((2, 2)), np.diag([1.0, 4.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        triplet = pencil.refine(1j)
    assert triplet.value == pytest.approx(1j, abs=1e-15)
    assert abs(triplet.right[0]) == pytest.approx(1.0) and abs(triplet.right[1]) < 1e-15
    assert abs(triplet.left[0]) == pytest.approx(1.0) and abs(triplet.left[1]) < 1e-15


@pytest.mark.parametrize("damping", [0.0, 0.5])
def test_a_singular_stiffness_is_an_error_not_a_warning(damping):
    """K singular (the divergence load): LinAlgError, which the callers catch, and no
    warning of scipy's printed before it."""
    K = np.array([[1.0, 1.0], [1.0, 1.0]])
    pencil = QuadraticPencil(np.eye(2), damping * np.eye(2), K)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(np.linalg.LinAlgError, match="singular"):
            pencil.low_eigenvalues(4)
