"""Plugin libraries from Python under the command line's trust rules: a world file's
unpinned libraries are refused (and `cl1.check` validates without opening them) until the
caller loads them by path."""

import pytest

import cl1

PENDULUM = "worlds/pendulum_upright.toml"


def test_untrusted_plugins_are_refused_until_loaded_by_path(repo, cli, plugin_library, monkeypatch):
    monkeypatch.chdir(repo)  # messages name the world file as it was given
    pendulum, matern = plugin_library("cl1_pendulum"), plugin_library("cl1_matern")
    if any(p["path"] == str(pendulum.resolve()) for p in cl1.plugins.loaded()):
        pytest.fail("run this test in a fresh process: the pendulum plugin is already trusted")
    with pytest.raises(cl1.BadInput) as err:
        cl1.World.load(PENDULUM)
    done = cli("run", PENDULUM, check_status=(2,))
    assert str(err.value).splitlines()[0] in done.stderr
    partial = cl1.check(PENDULUM)
    assert partial["valid"] is False
    assert "system" in [u["field"] for u in partial["unvalidated"]]
    assert partial["refusal"] == str(err.value)

    info = cl1.plugins.load(pendulum)
    assert info["name"] == "cl1_pendulum" and info["path"] == str(pendulum.resolve())
    assert "inverted_pendulum" in sum(info["provides"].values(), [])
    cl1.plugins.load(matern)
    world = cl1.World.load(PENDULUM)
    report = world.check()
    assert report["system"]["name"] == "inverted_pendulum"
    assert "run" in report["commands"]
    assert cl1.check(PENDULUM)["valid"] is True
