"""Where units of episodes run: in the training process, a pool of local processes, or Ray.

Every backend returns the units' results in the order of the specs, and a unit's result depends on
its spec alone (:mod:`pydesc.learn.episodes`), so the same seed gives the same episodes whatever
the number of workers or the backend.

* ``workers == 1``: in-process, no pickling.
* ``workers > 1``: a ``ProcessPoolExecutor`` with the ``spawn`` start method (rayon's thread pool
  and torch's do not survive ``fork``). The round's network is written once to a file the workers
  load (a few MB instead of pickling it per unit). A worker that dies (segfault, OOM kill) breaks
  the pool: it is rebuilt and the units without a result are run again, up to ``max_restarts``
  times per call.
* Ray (``backend="ray"`` with a cluster address): one remote task per unit, weights shared via
  the object store; Ray retries a task whose worker died.
"""

from __future__ import annotations

import multiprocessing
import os
import tempfile
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

import torch

from pydesc.learn.episodes import UnitResult, UnitSpec, run_unit
from pydesc.learn.networks import MultiStepQNet, TwoStepQNet

__all__ = ["LocalRollouts", "RayRollouts", "RolloutError", "make_rollouts"]


class RolloutError(RuntimeError):
    """Episode collection failed for good (workers keep dying, or a unit raised)."""


Net = TwoStepQNet | MultiStepQNet

# ---------------------------------------------------------------- worker side
_WORKER_NET: dict[str, Any] = {}


def _worker_init(rayon_threads: str) -> None:
    os.environ.setdefault("RAYON_NUM_THREADS", rayon_threads)
    torch.set_num_threads(1)


def _worker_net(weights_file: str, key: str) -> Net | None:
    if not weights_file:
        return None
    if _WORKER_NET.get("key") != key:
        blob = torch.load(weights_file, weights_only=True)
        net = _build(blob["kind"], blob["dims"])
        net.load_state_dict(blob["state"])
        _WORKER_NET.update(key=key, net=net.eval())
    return _WORKER_NET["net"]


def _worker_run(spec: UnitSpec, weights_file: str) -> UnitResult:
    return run_unit(spec, _worker_net(weights_file, spec.weights_key), in_worker=True)


def _build(kind: str, dims: list[int]) -> Net:
    if kind == "multi-step":
        return MultiStepQNet(*dims)
    return TwoStepQNet(*dims)


def net_blob(net: Net) -> dict[str, Any]:
    """A plain-tensor description of ``net`` (kind, dims, state), loadable with ``weights_only``."""
    if isinstance(net, MultiStepQNet):
        kind, dims = "multi-step", [net.channels, net.state_dim, net.action_dim]
    else:
        kind, dims = "two-step", [net.channels, net.vector_dim]
    return {
        "kind": kind,
        "dims": dims,
        "state": {k: v.detach().cpu().clone() for k, v in net.state_dict().items()},
    }


# ---------------------------------------------------------------- backends
class LocalRollouts:
    """In-process (1 worker) or a spawn-started process pool (``workers`` > 1)."""

    def __init__(self, workers: int = 1, max_restarts: int = 3) -> None:
        if workers < 1:
            raise ValueError(f"invalid argument `workers`: expected >= 1, got {workers}")
        self.workers = workers
        self.max_restarts = max_restarts
        self.restarts = 0
        """Pool rebuilds after a worker died (all calls)."""
        self._pool: ProcessPoolExecutor | None = None
        self._tmp = tempfile.TemporaryDirectory(prefix="pydesc-rollouts-")

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        self._tmp.cleanup()

    def __enter__(self) -> LocalRollouts:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _new_pool(self) -> ProcessPoolExecutor:
        # Each worker's Rust core gets an equal share of the cores.
        share = str(max(1, (os.cpu_count() or 1) // self.workers))
        return ProcessPoolExecutor(
            self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_worker_init,
            initargs=(share,),
        )

    def run(
        self,
        specs: Sequence[UnitSpec],
        net: Net | None,
        on_result: Callable[[UnitResult], None] | None = None,
    ) -> list[UnitResult]:
        """Results of ``specs`` in order; ``on_result`` is called as each unit finishes (progress)."""
        done = on_result or (lambda _r: None)
        if self.workers == 1:
            out = []
            for s in specs:
                out.append(run_unit(s, net))
                done(out[-1])
            return out
        weights_file = ""
        if net is not None:
            weights_file = str(Path(self._tmp.name) / f"{specs[0].weights_key or 'net'}.pt")
            torch.save(net_blob(net), weights_file)
        results: dict[int, UnitResult] = {}
        attempts = 0
        while len(results) < len(specs):
            if self._pool is None:
                self._pool = self._new_pool()
            todo = [i for i in range(len(specs)) if i not in results]
            futures = {self._pool.submit(_worker_run, specs[i], weights_file): i for i in todo}
            try:
                for fut in as_completed(futures):
                    results[futures[fut]] = fut.result()
                    done(results[futures[fut]])
            except BrokenProcessPool:
                # A worker died; its pool is unusable. Rebuild it and redo what has no result.
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None
                attempts += 1
                self.restarts += 1
                if attempts > self.max_restarts:
                    raise RolloutError(
                        f"rollout workers died {attempts} times in one collection; giving up. "
                        "Workers are started with 'spawn', which re-imports your main module: a "
                        "script that trains at import time must guard it with "
                        "`if __name__ == '__main__':` (or use workers=1)"
                    ) from None
        return [results[i] for i in range(len(specs))]


class RayRollouts:
    """Units as Ray tasks on the cluster at ``address`` (``pip install ray``)."""

    def __init__(self, address: str, max_retries: int = 3) -> None:
        try:
            import ray
        except ImportError:
            raise RolloutError(
                "the ray backend needs Ray: `pip install ray` (or use the local backend)"
            ) from None
        self._ray = ray
        if not ray.is_initialized():
            ray.init(address=address, ignore_reinit_error=True)
        self._task = ray.remote(max_retries=max_retries)(_ray_run)

    def run(
        self,
        specs: Sequence[UnitSpec],
        net: Net | None,
        on_result: Callable[[UnitResult], None] | None = None,
    ) -> list[UnitResult]:
        ref = self._ray.put(None if net is None else net_blob(net))
        out = self._ray.get([self._task.remote(s, ref) for s in specs])
        for r in out:
            if on_result is not None:
                on_result(r)
        return out

    def close(self) -> None:
        pass


def _ray_run(spec: UnitSpec, blob: dict[str, Any] | None) -> UnitResult:
    net = None
    if blob is not None:
        net = _build(blob["kind"], blob["dims"])
        net.load_state_dict(blob["state"])
    return run_unit(spec, net, in_worker=True)


def make_rollouts(backend: str, workers: int, ray_address: str | None = None) -> LocalRollouts | RayRollouts:
    if backend == "ray":
        if not ray_address:
            raise RolloutError("the ray backend needs a cluster address (--ray-address)")
        return RayRollouts(ray_address)
    return LocalRollouts(workers)
