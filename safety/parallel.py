"""Filtering many plans on several CPU cores: worker processes, each with its own `SafetyFilter`.

`filter_parallel(config, inputs, workers)` yields one `FilterResult` per input, in input order, whatever
the number of workers. A plan's result does not depend on the plans filtered before it (the solver
structures are reused, but nothing of an earlier solve carries over: safety.osqp_structure), so the results
equal a sequential run's bit for bit; only `solve_ms` is each call's own wall time, inside its worker. (Not
under a time budget, `time_budget_ms`: how far a search gets then depends on the machine's speed and load.)
Processes, not threads: most of a plan's time is Python and numpy bookkeeping under the GIL.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from safety.config import FilterConfig
from safety.input import FilterInput
from safety.result import FilterResult

CHUNK = 4  # plans handed to a worker at a time (a few, so that slow plans spread over the workers)

_WORKER_FILTER = None  # the SafetyFilter of this worker process


def _start_worker(config: FilterConfig, warm_up: tuple[int, float] | None) -> None:
    global _WORKER_FILTER
    from safety.filter import SafetyFilter

    _WORKER_FILTER = SafetyFilter(config)
    if warm_up is not None:
        _WORKER_FILTER.warm_up(*warm_up)


def _filter_one(inp: FilterInput) -> FilterResult:
    return _WORKER_FILTER.filter(inp)


def filter_parallel(config: FilterConfig, inputs: Sequence[FilterInput], workers: int,
                    warm_up: tuple[int, float] | None = None) -> Iterator[FilterResult]:
    """Results of `SafetyFilter(config).filter` for every input, in order, from `workers` (>= 1; at most one
    per input) processes (fork where the platform has it: workers start at once and need no importable
    __main__). `warm_up` (horizon, dt): each worker first runs `SafetyFilter.warm_up` with them, so that
    no plan's `solve_ms` carries the process's loading."""
    if workers < 1:
        raise ValueError(f"workers = {workers} must be >= 1")
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
    with ProcessPoolExecutor(max(1, min(workers, len(inputs))), mp_context=mp.get_context(method),
                             initializer=_start_worker, initargs=(config, warm_up)) as pool:
        try:
            yield from pool.map(_filter_one, inputs, chunksize=CHUNK)
        except BaseException:
            pool.shutdown(cancel_futures=True)
            raise
