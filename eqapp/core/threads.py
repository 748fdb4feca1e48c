"""BLAS and OpenMP threads: one per process around the core's small linear algebra.

The core's matrix work is many small products and banded solves. OpenBLAS would split each
over every core; on a loaded 2-core machine those threads fight each other and every other
process (a 33,000-row banded solve took 869 ms with 2 threads beside a busy process and
18.5 ms with one), and two batch workers would each start their own. scikit-learn does the
same with threadpoolctl; the controller is built once (it inspects the loaded libraries,
~20 ms), a limit costs ~0.02 ms.
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Iterator

#: For worker processes started by eqapp (batch): set before numpy loads its BLAS.
SINGLE_THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "BLIS_NUM_THREADS": "1",
}


@functools.cache
def _controller():
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


#: set once the whole process runs one thread (the window, a batch worker): the per-call
#: limit, ~0.7 ms of set_num_threads calls, is then skipped
_process_limited = False


@contextlib.contextmanager
def single_threaded() -> Iterator[None]:
    """BLAS and OpenMP limited to one thread inside the block (nesting is fine)."""
    if _process_limited or os.environ.get("EQAPP_BLAS_THREADS") == "native":
        yield  # already one thread, or native threads asked for (benchmark comparisons)
        return
    with _controller().limit(limits=1):
        yield


def limit_process_threads() -> None:
    """One BLAS/OpenMP thread in this whole process, for a worker that runs many clips (the
    environment for libraries not loaded yet, threadpoolctl for those already loaded)."""
    global _process_limited
    os.environ.update(SINGLE_THREAD_ENV)
    _controller().limit(limits=1)
    _process_limited = True


def blas_threads() -> int:
    """The most threads any loaded BLAS/OpenMP library of this process would use now."""
    return max((lib["num_threads"] for lib in _controller().info()), default=1)
