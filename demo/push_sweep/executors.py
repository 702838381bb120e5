"""Where the push sweep's simulations run: in this process, a local process pool, or a Dask
distributed cluster. All three take tagged cases and hand back (tag, result) as simulations
finish, in any order; the sweep's numbers do not depend on which one ran them.

Pool workers and Dask workers both run BLAS single-threaded (Dask's nanny does so by default;
the pool is started with OMP/MKL/OPENBLAS_NUM_THREADS=1), so floating-point sums are done the
same way everywhere and the workers do not oversubscribe the cores.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Hashable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Protocol

from dcm_stepping.demo.push_sweep.cases import CaseResult, PushCase, simulate_case

SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
DASK_INSTALL_HINT = 'pip install "dcm-stepping[dask]" (or pip install "dask[distributed]")'


def local_cores() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


class Runner(Protocol):
    """Runs cases somewhere. `submit` queues one; `next_result` blocks until any queued case
    has finished and returns its tag and result (re-raising the simulation's error)."""

    name: str

    def submit(self, tag: Hashable, case: PushCase) -> None: ...

    def next_result(self) -> tuple[Hashable, CaseResult]: ...


class SerialRunner:
    """In this process, one case at a time, in submission order (tests and debugging)."""

    def __init__(self, simulate: Callable[[PushCase], CaseResult] = simulate_case) -> None:
        self.name = "serial (this process)"
        self._simulate = simulate
        self._queue: list[tuple[Hashable, PushCase]] = []

    def submit(self, tag: Hashable, case: PushCase) -> None:
        self._queue.append((tag, case))

    def next_result(self) -> tuple[Hashable, CaseResult]:
        tag, case = self._queue.pop(0)
        return tag, self._simulate(case)

    def __enter__(self) -> SerialRunner:
        return self

    def __exit__(self, *exc) -> None:
        self._queue.clear()


class ProcessPoolRunner:
    """A local pool of `workers` fresh (spawned) processes with single-threaded BLAS."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self.name = f"process pool ({workers} worker{'s' if workers > 1 else ''})"
        self._pool: ProcessPoolExecutor | None = None
        self._pending: dict[Future, Hashable] = {}
        self._saved_env: dict[str, str | None] = {}

    def __enter__(self) -> ProcessPoolRunner:
        import multiprocessing

        # spawned workers inherit the environment at their start (the first submits)
        self._saved_env = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
        os.environ.update(SINGLE_THREAD_ENV)
        self._pool = ProcessPoolExecutor(
            self.workers, mp_context=multiprocessing.get_context("spawn")
        )
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        for key, value in self._saved_env.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value

    def submit(self, tag: Hashable, case: PushCase) -> None:
        assert self._pool is not None, "use ProcessPoolRunner as a context manager"
        self._pending[self._pool.submit(simulate_case, case)] = tag

    def next_result(self) -> tuple[Hashable, CaseResult]:
        done, _ = wait(self._pending, return_when=FIRST_COMPLETED)
        future = next(iter(done))
        tag = self._pending.pop(future)
        return tag, future.result()


class DaskRunner:
    """A Dask distributed cluster at `address` (e.g. tcp://10.0.0.5:8786). Its workers must be
    able to import this package (install it there, same version)."""

    def __init__(self, address: str) -> None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise ValueError(
                f"--scheduler needs dask.distributed, which is not installed: {DASK_INSTALL_HINT}"
            ) from None
        self.address = address
        self.name = f"dask cluster at {address}"
        self._client = None
        self._completed = None
        self._pending: dict[str, tuple[object, Hashable]] = {}  # key: (future, tag)

    def __enter__(self) -> DaskRunner:
        from distributed import Client, as_completed

        try:
            self._client = Client(self.address, timeout="30s")
        except OSError as error:
            raise ValueError(
                f"cannot reach the Dask scheduler at {self.address}: {error}"
            ) from None
        n = len(self._client.scheduler_info().get("workers", {}))
        self.name = f"dask cluster at {self.address} ({n} workers)"
        self._completed = as_completed()
        return self

    def __exit__(self, *exc) -> None:
        if self._client is not None:
            for future, _ in self._pending.values():  # left over after an error or Ctrl-C
                future.cancel()
            self._pending.clear()
            self._client.close()

    def submit(self, tag: Hashable, case: PushCase) -> None:
        assert self._client is not None, "use DaskRunner as a context manager"
        future = self._client.submit(simulate_case, case, pure=False)
        self._pending[future.key] = (future, tag)
        self._completed.add(future)

    def next_result(self) -> tuple[Hashable, CaseResult]:
        future = next(self._completed)
        _, tag = self._pending.pop(future.key)
        return tag, future.result()


def make_runner(workers: int | None = None, scheduler: str | None = None) -> Runner:
    """A Dask runner when `scheduler` is given, else a local pool (all cores by default)."""
    if scheduler is not None:
        if workers is not None:
            raise ValueError(
                "--workers sets the local process pool; with --scheduler the cluster's "
                "workers run the sweep (give one or the other)"
            )
        return DaskRunner(scheduler)
    return ProcessPoolRunner(workers if workers is not None else local_cores())
