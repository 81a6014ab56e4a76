"""Root test configuration.

BLAS threads are capped to one before numpy is imported: the engine's time loops work on tiny
matrices, which a threaded BLAS only slows down (and two test workers would oversubscribe 2 cores).
"""
import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
