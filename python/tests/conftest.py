"""Shared fixtures: the `agent` binary of this repository and a small reach run trained by it."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

#: The repository root (python/tests/ is two levels below it).
REPO = Path(__file__).resolve().parents[2]


def agent_binary() -> Path:
    """The `agent` binary: $FETCH_RAPIER_AGENT, else the release build of this repository (in
    $CARGO_TARGET_DIR or target/), else `agent` on PATH."""
    if os.environ.get("FETCH_RAPIER_AGENT"):
        return Path(os.environ["FETCH_RAPIER_AGENT"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    for candidate in (target / "x86_64-unknown-linux-gnu" / "release" / "agent", target / "release" / "agent"):
        if candidate.is_file():
            return candidate
    found = shutil.which("agent")
    if found:
        return Path(found)
    raise RuntimeError(
        "the tests need the agent binary: run `cargo build --release` at the repository root "
        "or set FETCH_RAPIER_AGENT"
    )


def run_agent(*args: str) -> str:
    """Runs `agent ARGS` on one thread and returns its standard output."""
    result = subprocess.run(
        [str(agent_binary()), *args], capture_output=True, text=True, check=False, timeout=600,
        env={**os.environ, "MATMUL_NUM_THREADS": "1"},
    )
    if result.returncode != 0:
        raise RuntimeError(f"agent {' '.join(args)} failed ({result.returncode}): {result.stderr}")
    return result.stdout


@pytest.fixture(scope="session")
def reach_run(tmp_path_factory) -> Path:
    """A FetchReach run of 3 cycles (about 2 s of training), trained by the agent binary."""
    out = tmp_path_factory.mktemp("runs") / "reach"
    run_agent(
        "reach", "--epochs", "1", "--cycles", "3", "--eval-episodes", "10", "--random-steps", "1000",
        "--threads", "1", "--out", str(out),
    )
    return out


@pytest.fixture(scope="session")
def pick_place_run(tmp_path_factory) -> Path:
    """A FetchPickAndPlace run of 2 cycles (a few seconds; its policy is barely trained, which does not
    matter for comparing numbers), trained by the agent binary."""
    out = tmp_path_factory.mktemp("runs") / "pick-place"
    run_agent(
        "pick-place", "--epochs", "1", "--cycles", "2", "--eval-episodes", "10", "--random-steps", "500",
        "--threads", "1", "--out", str(out),
    )
    return out
