"""The extension's own lock file pins the crates it shares with the `agent` binary to the root lock file's
versions, so that the physics in Python is the binary's (the vector-env and load_policy tests compare
them bit for bit, but only with the binary built from the same versions)."""

from __future__ import annotations

import re
from collections import defaultdict

from conftest import REPO


def locked_versions(path) -> dict[str, set[str]]:
    """Package name -> versions in a Cargo.lock."""
    versions = defaultdict(set)
    for name, version in re.findall(r'^name = "([^"]+)"\nversion = "([^"]+)"', path.read_text(), re.M):
        versions[name].add(version)
    return versions


def test_shared_crates_have_the_root_lock_files_versions():
    root = locked_versions(REPO / "Cargo.lock")
    python = locked_versions(REPO / "python" / "Cargo.lock")
    shared = sorted(set(root) & set(python))
    assert {"rapier3d", "sim", "agent", "matrixmultiply"} <= set(shared)
    # Each version the extension locks must be one the root locks (the root may hold more, for its tests).
    differ = {name: (sorted(root[name]), sorted(python[name])) for name in shared if not python[name] <= root[name]}
    assert differ == {}, (
        "python/Cargo.lock differs from Cargo.lock (root, python): "
        f"{differ}; copy the root Cargo.lock to python/Cargo.lock and build the extension once to add its own crates"
    )
