"""Shared fixtures: the repository, the `cl1` binary the bindings are compared with, and the
plugin libraries (built by `cargo build --release` / `cargo test --workspace --release`)."""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
RELEASE = REPO / "target" / "release"


def _binary() -> pathlib.Path:
    return pathlib.Path(os.environ.get("CL1_BIN", RELEASE / "cl1"))


@pytest.fixture(scope="session")
def repo() -> pathlib.Path:
    return REPO


@pytest.fixture(scope="session")
def cli():
    """Runs the `cl1` binary (CL1_BIN, default target/release/cl1) with the given arguments
    from the repository root; returns the CompletedProcess."""
    binary = _binary()
    if not binary.is_file():
        pytest.fail(f"{binary} is missing: build it with `cargo build --release` (or set CL1_BIN)")

    def run(*args, check_status=(0,)):
        done = subprocess.run(
            [str(binary), *map(str, args)],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=600,
        )
        if check_status is not None and done.returncode not in check_status:
            raise AssertionError(
                f"cl1 {' '.join(map(str, args))} exited {done.returncode}:\n{done.stderr}"
            )
        return done

    return run


@pytest.fixture(scope="session")
def plugin_library():
    """The path of a plugin library (lib prefix and extension left out, as world files write
    it): target/release/, where `cargo build --workspace --release` puts it and the shipped
    world files name it; built there with `cargo build --release -p <package>` when missing
    (`cargo test` alone leaves the workspace's cdylibs in target/release/deps/ only)."""

    def find(name: str) -> pathlib.Path:
        file = f"lib{name}.so"
        if (RELEASE / file).is_file():
            return RELEASE / file
        package = name.replace("_", "-")
        done = subprocess.run(
            [os.environ.get("CARGO", "cargo"), "build", "--release", "--locked", "-p", package],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=1800,
        )
        if done.returncode != 0 or not (RELEASE / file).is_file():
            pytest.fail(f"`cargo build --release -p {package}` did not build {RELEASE / file}:\n{done.stderr}")
        return RELEASE / file

    return find
