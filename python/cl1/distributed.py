"""Monte Carlo beyond one process: a world's runs split into shards, each shard a task of an
existing engine, merged back into exactly the results of one ``World.run``.

The certify and plan stages run once here (:meth:`cl1.World.write_plan`); every shard tracks
that plan (:meth:`cl1.World.run_shard`: the runs ``i`` with ``i mod shards = k − 1``, whose
seeds depend on ``i`` only), and :meth:`cl1.World.merge` checks that the shards form one
complete split and assembles the results — the same ``results.json`` as a single run.

Engines:

* ``"ray"`` — one Ray task per shard (``ray.init()`` is called with ``num_cpus=shards`` when
  no cluster is connected, and shut down afterwards);
* ``"local"`` — the shards one after another in this process (for tests, and as the reference
  the engines must agree with).
"""

from __future__ import annotations

import os
from typing import Optional, Sequence

from ._cl1 import Results, World

__all__ = ["run", "run_shard_task"]


def run_shard_task(
    path: str,
    trust_plugins: bool,
    shard: tuple,
    plan: str,
    runs: Optional[int],
    seed: Optional[int],
    modes: Optional[Sequence[str]],
    jobs: Optional[int],
    traces: Optional[str],
) -> str:
    """One shard, from the world file's path (what an engine's worker runs): the partial's
    JSON text."""
    world = World.load(path, trust_plugins=trust_plugins)
    _, partial = world.run_shard(
        shard,
        plan=plan,
        runs=runs,
        seed=seed,
        modes=list(modes) if modes is not None else None,
        jobs=jobs,
        traces=traces,
    )
    return partial


def run(
    world,
    runs: Optional[int] = None,
    shards: int = 2,
    seed: Optional[int] = None,
    modes: Optional[Sequence[str]] = None,
    engine: str = "ray",
    jobs_per_shard: int = 1,
    traces: Optional[str] = None,
    trust_plugins: bool = False,
) -> Results:
    """Runs ``world`` (a path, or a :class:`cl1.World` loaded from a file) split into
    ``shards`` shards on ``engine`` and returns the merged :class:`cl1.Results`, equal to
    ``World.run(runs=runs, seed=seed, modes=modes)``."""
    if isinstance(world, World):
        w = world
        path = str(w.path)
    else:
        path = os.fspath(world)
        w = World.load(path, trust_plugins=trust_plugins)
    if not os.path.isfile(path):
        raise ValueError(f"distributed runs need a world file every worker can read, got {path!r}")
    if shards < 1:
        raise ValueError(f"expected at least one shard, got {shards}")
    modes = list(modes) if modes is not None else None
    plan = w.write_plan(runs=runs, seed=seed, modes=modes)
    args = [
        (path, trust_plugins, (k, shards), plan, runs, seed, modes, jobs_per_shard, traces)
        for k in range(1, shards + 1)
    ]
    if engine == "local":
        partials = [run_shard_task(*a) for a in args]
    elif engine == "ray":
        partials = _on_ray(args, shards)
    else:
        raise ValueError(f"unknown engine {engine!r}; expected 'ray' or 'local'")
    return w.merge(plan, partials)


def _on_ray(args, shards: int):
    try:
        import ray
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("engine='ray' needs Ray: pip install ray") from e
    started_here = not ray.is_initialized()
    if started_here:
        ray.init(num_cpus=shards, include_dashboard=False, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1)(run_shard_task)
        return ray.get([task.remote(*a) for a in args])
    finally:
        if started_here:
            ray.shutdown()
