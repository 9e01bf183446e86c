"""Sharded Monte Carlo from Python (issue #19): the shards of a split, run locally or as Ray
tasks, merge into exactly the results.json of one `World.run` and of `cl1 run`."""

import pytest

import cl1
from cl1 import distributed

WORLD = "worlds/dubins_forest.toml"


@pytest.fixture(scope="module")
def single(repo):
    world = cl1.World.load(str(repo / WORLD))
    return world.run(runs=3, seed=4).to_json()


@pytest.mark.parametrize("shards", [1, 2, 3])
def test_local_shards_merge_to_the_single_run(repo, single, shards):
    merged = distributed.run(str(repo / WORLD), runs=3, seed=4, shards=shards, engine="local")
    assert merged.to_json() == single


def test_the_merge_refuses_an_incomplete_split(repo):
    world = cl1.World.load(str(repo / WORLD))
    plan = world.write_plan(runs=2, seed=1)
    _, first = world.run_shard((1, 2), plan=plan, runs=2, seed=1)
    with pytest.raises(cl1.BadInput, match="shard 2/2 is missing"):
        world.merge(plan, [first])
    with pytest.raises(cl1.BadInput, match="--shard|1 ≤ K ≤ N"):
        world.run_shard((3, 2), plan=plan, runs=2, seed=1)


def test_ray_tasks_merge_to_the_single_run_and_the_cli(repo, single, cli, tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        merged = distributed.run(str(repo / WORLD), runs=3, seed=4, shards=2, engine="ray")
    finally:
        ray.shutdown()
    assert merged.to_json() == single
    out = tmp_path / "cli"
    cli("run", WORLD, "--runs", "3", "--seed", "4", "--quiet", "--out", out)
    assert (out / "results.json").read_text() == merged.to_json()
