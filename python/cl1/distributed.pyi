from typing import Optional, Sequence, Union
import os

from . import Results, World

def run_shard_task(
    path: str,
    trust_plugins: bool,
    shard: tuple[int, int],
    plan: str,
    runs: Optional[int],
    seed: Optional[int],
    modes: Optional[Sequence[str]],
    jobs: Optional[int],
    traces: Optional[str],
) -> str: ...
def run(
    world: Union[str, os.PathLike[str], World],
    runs: Optional[int] = None,
    shards: int = 2,
    seed: Optional[int] = None,
    modes: Optional[Sequence[str]] = None,
    engine: str = "ray",
    jobs_per_shard: int = 1,
    traces: Optional[str] = None,
    trust_plugins: bool = False,
) -> Results: ...
