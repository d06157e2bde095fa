"""Running a campaign: chunks of flights as tasks, results written as they
arrive, resumable.

Executors:

- ``dask``: Dask distributed. ``scheduler`` is the address of an existing
  cluster (``tcp://host:8786``); without it a ``LocalCluster`` with one
  single-threaded worker per core. Those local workers are threads of this
  process (``processes=False``): a chunk's flights run in one C call that
  releases the GIL, so threads fly in parallel without starting, importing
  and feeding worker processes (on 2 cores that start-up was 2.5 s and
  the campaign ran at 48 % of the plain-C loop; see bench/bench_mc.py).
  Every worker is probed first (it must import this package and load the
  batch library); one that cannot fails the campaign with that worker's
  error, not a hang.
- ``processes``: a local process pool (the default when Dask is not
  installed).
- ``serial``: this process only.

Whatever the executor, a chunk's rows depend only on the campaign and the
chunk's flight indices, so every executor writes identical rows.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.montecarlo.campaign import Campaign
from harness.montecarlo.engine import ChunkResult, chunks, fly_chunk, worker_probe
from harness.montecarlo.results import ResultStore
from pysim.errors import AlvapError, ConfigError, UserError

EXECUTORS = ("auto", "dask", "processes", "serial")


class WorkerError(UserError):
    """A worker could not run campaign tasks (missing package or library)."""


class Interrupted(AlvapError):
    """The campaign stopped before all chunks were written (resumable)."""


@dataclass
class RunSummary:
    executor: str
    workers: int
    chunks_total: int
    chunks_flown: int
    chunks_resumed: int
    flights: int
    wall_s: float
    worker_s: float  # sum of the workers' flying time of the flown chunks
    startup_s: float  # executor start (cluster, pool) and probe
    per_chunk: list[float] = field(default_factory=list)
    flights_flown: int = 0
    worker_cpu_s: float = 0.0  # sum of the workers' CPU time of the flown chunks


def have_dask() -> bool:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _serial(c: Campaign, todo: list[tuple[int, int, int]], workers: int,
            scheduler: str | None) -> Iterator[ChunkResult]:
    for i, s, e in todo:
        yield fly_chunk(c, i, s, e)


def _processes(c: Campaign, todo: list[tuple[int, int, int]], workers: int,
               scheduler: str | None) -> Iterator[ChunkResult]:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        pending = {pool.submit(fly_chunk, c, i, s, e) for i, s, e in todo}
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    yield f.result()
        finally:
            for f in pending:
                f.cancel()


def _dask(c: Campaign, todo: list[tuple[int, int, int]], workers: int,
          scheduler: str | None) -> Iterator[ChunkResult]:
    import logging

    from distributed import Client, LocalCluster, as_completed

    for name in ("distributed", "distributed.worker", "distributed.scheduler",
                 "distributed.nanny", "distributed.core", "distributed.http.proxy"):
        logging.getLogger(name).setLevel(logging.ERROR)
    cluster = None
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise WorkerError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
        else:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=False,
                                   dashboard_address=":0", silence_logs=logging.ERROR)
            client = Client(cluster)
        try:
            _probe(client, scheduler)
            futures = [client.submit(fly_chunk, c, i, s, e, pure=False,
                                     key=f"alvap-mc-{c.fingerprint()}-{i}-{time.time_ns()}")
                       for i, s, e in todo]
            try:
                for fut in as_completed(futures):
                    try:
                        yield fut.result()
                    except (ImportError, AttributeError) as exc:
                        raise WorkerError(
                            f"a Dask worker cannot run campaign tasks: {exc}; install alvap "
                            "on every worker (pip install 'alvap[mc]')") from None
            finally:
                client.cancel(futures)
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def _probe(client: Any, scheduler: str | None) -> None:
    where = scheduler or "the local cluster"
    try:
        info = client.scheduler_info()
        if not info.get("workers"):
            client.wait_for_workers(1, timeout=30)
        client.run(worker_probe)
    except (ImportError, AttributeError) as exc:
        raise WorkerError(f"a Dask worker of {where} cannot import the campaign code: {exc}; "
                          "install alvap on every worker (pip install 'alvap[mc]')") from None
    except AlvapError as exc:
        raise WorkerError(f"a Dask worker of {where}: {exc}") from None
    except TimeoutError:
        raise WorkerError(f"{where}: no worker joined within 30 s") from None


RUNNERS: dict[str, Callable[..., Iterator[ChunkResult]]] = {
    "serial": _serial, "processes": _processes, "dask": _dask,
}


def run_campaign(c: Campaign, out: Path, *, executor: str = "auto", workers: int | None = None,
                 scheduler: str | None = None, fmt: str | None = None, resume: bool = True,
                 progress: bool = True, stop_after: int | None = None) -> RunSummary:
    """Fly every chunk not yet on disk and write it as it arrives.

    ``stop_after`` (tests) raises :class:`Interrupted` after that many chunks,
    as a Ctrl-C would.
    """
    if executor not in EXECUTORS:
        raise ConfigError(f"--executor {executor!r}: one of {', '.join(EXECUTORS)}")
    if scheduler and executor not in ("auto", "dask"):
        raise ConfigError("--scheduler needs the dask executor")
    if executor == "auto":
        executor = "dask" if have_dask() else "processes"
    if executor == "dask" and not have_dask():
        raise ConfigError("the dask executor needs Dask distributed "
                          "(pip install 'alvap[mc]'), or use --executor processes")
    nworkers = workers if workers else _cpu_count()
    if nworkers < 1:
        raise ConfigError(f"--workers {nworkers}: must be >= 1")
    store = ResultStore(out, fmt)
    store.begin(c.to_dict(), resume=resume)
    all_chunks = chunks(c)
    done = store.done() if resume else set()
    todo = [ch for ch in all_chunks if ch[0] not in done]
    if executor == "processes" and nworkers == 1:
        executor = "serial"
    t0 = time.perf_counter()
    bar = _progress(c, len(all_chunks), done, progress)
    summary = RunSummary(executor, nworkers, len(all_chunks), 0, len(done), c.flights, 0.0,
                         0.0, 0.0)
    first = True
    try:
        if todo:
            for res in RUNNERS[executor](c, todo, nworkers, scheduler):
                if first:
                    summary.startup_s = time.perf_counter() - t0 - res.seconds
                    first = False
                store.write_chunk(res.chunk, res.rows, res.series)
                summary.chunks_flown += 1
                summary.flights_flown += int(res.rows["flight"].size // max(len(c.variants), 1))
                summary.worker_s += res.seconds
                summary.worker_cpu_s += res.cpu_s
                summary.per_chunk.append(res.seconds)
                if bar is not None:
                    bar.update(int(res.rows["flight"].size // max(len(c.variants), 1)))
                if stop_after is not None and summary.chunks_flown >= stop_after:
                    raise Interrupted(f"stopped after {stop_after} chunk(s)")
    except KeyboardInterrupt:
        raise Interrupted(f"interrupted: {summary.chunks_flown + len(done)} of "
                          f"{len(all_chunks)} chunks written to {out}; run the same "
                          "command again to resume") from None
    finally:
        if bar is not None:
            bar.close()
    summary.wall_s = time.perf_counter() - t0
    store.write_all_rows()
    return summary


def _progress(c: Campaign, total_chunks: int, done: set[int], enabled: bool) -> Any:
    if not enabled or not sys.stderr.isatty():
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    tqdm.monitor_interval = 0
    already = sum(min(c.chunk_flights, c.flights - i * c.chunk_flights) for i in done)
    return tqdm(total=c.flights, initial=already, unit="flight", desc=c.name, file=sys.stderr,
                smoothing=0.1, dynamic_ncols=True)
