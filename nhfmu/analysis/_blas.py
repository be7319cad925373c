"""One BLAS thread for the small dense problems of the analysis.

The eigenproblems here are small (2N x 2N); OpenBLAS spreading each over threads makes them 2-4x
slower on a 2-core machine (N = 100 flutter load: 1.4 s threaded, 0.4 s single-threaded), and in
process-pool or dask sweeps the threads of the workers oversubscribe the cores anyway."""

from __future__ import annotations

import functools

from threadpoolctl import threadpool_limits


def single_blas_thread(func):
    """Decorate ``func`` to run with one BLAS thread (threadpoolctl); returns the wrapper."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with threadpool_limits(limits=1, user_api="blas"):
            return func(*args, **kwargs)

    return wrapper


__all__ = ["single_blas_thread"]
