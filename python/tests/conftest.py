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
    """The path of a plugin library in target/release (lib prefix and extension left out, as
    world files write it), failing when it was not built."""

    def find(name: str) -> pathlib.Path:
        path = RELEASE / f"lib{name}.so"
        if not path.is_file():
            pytest.fail(f"{path} is missing: build it with `cargo build --release -p {name.replace('_', '-')}`")
        return path

    return find
