"""The execution back ends of a sweep: where the chunks of variants run.

Both split the pending cases into chunks and hand each finished chunk to
``on_chunk(chunk, rows, keep)``: ``rows`` as :func:`_run_chunk` returns them,
``keep`` False when the machinery failed (a lost Dask worker) rather than the
variants, so that the rows are not checkpointed and a rerun retries them.

- local (default): each chunk is one :func:`flexarm.simulate_batch` call on
  the C++ thread pool of this process (every core, GIL released);
- Dask (``client=``): the chunks are submitted to the cluster, where each
  worker rebuilds the arms from their dictionaries and runs the same chunk
  function.
"""

from __future__ import annotations

import math
import os
from typing import Callable, Mapping

from .chunk import _error_text, _run_chunk

OnChunk = Callable[[list, list, bool], None]


def _run_local(todo: list, task_common: Mapping, chunk_size: int | None, threads: int | None,
               on_chunk: OnChunk) -> None:
    """Run the chunks one after the other in this process (default: 4 variants per thread)."""
    size = chunk_size or max(1, 4 * (threads or os.cpu_count() or 1))
    for start in range(0, len(todo), size):
        chunk = todo[start:start + size]
        on_chunk(chunk, _run_chunk({**task_common, "cases": chunk, "threads": threads}), True)


def _failed_chunk_rows(chunk: list, err: BaseException) -> list[dict]:
    return [{"case_id": cid, "values": {}, "vectors": {}, "trajectory": None,
             "error": f"chunk failed on the cluster: {_error_text(err)}"} for cid, _ in chunk]


def _run_dask(client, todo: list, task_common: Mapping, chunk_size: int | None, threads: int | None,
              on_chunk: OnChunk) -> None:
    """Submit the chunks to a Dask cluster (about 4 per worker thread, at most 64 variants each)."""
    if not todo:
        return
    from distributed import as_completed

    total_threads = max(1, sum(client.nthreads().values()))
    size = chunk_size or max(1, min(64, math.ceil(len(todo) / (4 * total_threads))))
    chunks = [todo[s:s + size] for s in range(0, len(todo), size)]
    tasks = [{**task_common, "cases": c, "threads": threads or 1} for c in chunks]
    futures = client.map(_run_chunk, tasks, pure=False)
    index_of = {f.key: i for i, f in enumerate(futures)}
    try:
        for future in as_completed(futures):
            chunk = chunks[index_of[future.key]]
            try:
                rows = future.result()
            except Exception as err:  # the machinery failed (worker lost ...): not checkpointed
                on_chunk(chunk, _failed_chunk_rows(chunk, err), False)
            else:
                on_chunk(chunk, rows, True)
    except BaseException:
        client.cancel(futures)
        raise


def _run_chunks(client, todo: list, task_common: Mapping, chunk_size: int | None, threads: int | None,
                on_chunk: OnChunk) -> None:
    """Run the pending cases on the local back end (client None) or on the Dask cluster of `client`."""
    if client is None:
        _run_local(todo, task_common, chunk_size, threads, on_chunk)
    else:
        _run_dask(client, todo, task_common, chunk_size, threads, on_chunk)
