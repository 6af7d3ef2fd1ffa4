"""wbc: compare whole-body controllers of humanoid robots on identical MuJoCo experiments."""

from wbc.errors import WbcError

__version__ = "0.1.0"
__all__ = ["WbcError", "__version__", "single_threaded_blas"]


def single_threaded_blas():
    """Limit BLAS/OpenMP to one thread (a context manager, threadpoolctl).

    The matrices of a control step are 26×26 at most: threads only add hand-off latency, and
    with one run per core (the benchmark's process pool) they oversubscribe the CPU — measured
    here, a threaded OpenBLAS slowed a 2-process sweep by more than 10×. The runner wraps every
    run in this.
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1)
