"""Ordered parallel map for the batch explorations: a local process pool or a Ray cluster.

`ordered_map(fn, items, setup=..., workers=..., backend=...)` yields `fn(setup, item)` for
every item, in the items' order, as results arrive, so a caller appends them to an
append-only dataset as it goes (a killed run loses only the items in flight). Every item must
carry what makes its result (the batch trials are seeded by run seed and trial index), so the
results do not depend on the backend or the worker count.

Backends:
- `local`: `workers` spawned processes (spawn, not fork: the caller may hold rclpy/DDS
  threads, and a forked child of a threaded parent can crash in them); one worker runs
  in-process.
- `ray`: Ray tasks (an optional dependency: requirements-cluster.txt). `address` None starts
  a local Ray with `workers` CPUs for the call and stops it afterwards; "auto" or
  "HOST:PORT" joins a running cluster (docs/cluster.md), which then sets the parallelism.
  `fn` and `setup` travel by pickle, so every Ray node needs this package installed.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Iterable, Iterator
from typing import Any

BACKENDS = ("local", "ray")

_WORKER: tuple[Callable, Any] | None = None


def _pool_init(fn: Callable, setup: Any) -> None:
    global _WORKER
    _WORKER = (fn, setup)


def _pool_call(item: Any) -> Any:
    fn, setup = _WORKER
    return fn(setup, item)


def _ray_call(fn: Callable, setup: Any, item: Any) -> Any:
    return fn(setup, item)


class BackendError(RuntimeError):
    """A backend that cannot run here (unknown, or Ray not installed / not reachable)."""


def import_ray():
    try:
        import ray
    except ImportError as exc:
        raise BackendError("the ray backend needs Ray: pip install -r "
                           "requirements-cluster.txt (docs/cluster.md)") from exc
    return ray


def ordered_map(fn: Callable[[Any, Any], Any], items: Iterable, *, setup: Any = None,
                workers: int = 1, backend: str = "local", address: str | None = None
                ) -> Iterator:
    """fn(setup, item) for each item, yielded in the items' order (see the module
    docstring). `fn` must be a module-level function (it is pickled by reference)."""
    if backend not in BACKENDS:
        raise BackendError(f"unknown backend {backend!r} (one of {', '.join(BACKENDS)})")
    if workers < 1:
        raise BackendError(f"workers must be >= 1, got {workers}")
    if backend == "ray":
        return _ray_map(fn, list(items), setup, workers, address)
    return _local_map(fn, list(items), setup, workers)


def _local_map(fn, items, setup, workers) -> Iterator:
    if workers == 1:
        for item in items:
            yield fn(setup, item)
        return
    with mp.get_context("spawn").Pool(workers, initializer=_pool_init,
                                      initargs=(fn, setup)) as pool:
        yield from pool.imap(_pool_call, items, chunksize=1)


def _ray_map(fn, items, setup, workers, address) -> Iterator:
    ray = import_ray()
    started = False
    if not ray.is_initialized():
        kwargs = dict(include_dashboard=False, log_to_driver=False,
                      configure_logging=False)
        try:
            if address in (None, "", "local"):
                ray.init(num_cpus=workers, **kwargs)
            else:
                ray.init(address=address, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise BackendError(f"cannot start or reach Ray (address {address!r}): {exc}") \
                from exc
        started = True
    try:
        # the cluster's CPUs, not those free right now (0 while another job runs)
        cpus = int(ray.cluster_resources().get("CPU", workers)) if address else workers
        task = ray.remote(num_cpus=1, max_retries=2)(_ray_call)
        setup_ref, fn_ref = ray.put(setup), ray.put(fn)
        # Up to 4 tasks a CPU in flight or finished-but-not-yet-yielded: a slow trial at the
        # head of the order does not idle the workers (later ones run on and wait here), and
        # a killed run loses at most that many.
        limit = 4 * max(cpus, 1)
        running: dict = {}  # ObjectRef -> item index
        done: dict = {}  # item index -> result, until its turn
        submitted = yielded = 0
        while yielded < len(items):
            while submitted < len(items) and len(running) + len(done) < limit:
                running[task.remote(fn_ref, setup_ref, items[submitted])] = submitted
                submitted += 1
            if yielded not in done:
                ready, _ = ray.wait(list(running), num_returns=1)
                for ref in ready:
                    done[running.pop(ref)] = ray.get(ref)
                continue
            yield done.pop(yielded)
            yielded += 1
    finally:
        if started:
            ray.shutdown()
