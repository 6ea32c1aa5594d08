"""Shared fixtures of the Python tests: the repository root and the `flexarm` binary."""

import os
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
SCENES = REPO / "scenes"


@pytest.fixture(scope="session")
def flexarm_bin() -> Path:
    """The command-line tool: $FLEXARM_BIN, the workspace's target/{debug,release}/flexarm, or
    `flexarm` on PATH. Missing, the test is skipped, unless $FLEXARM_REQUIRE_CLI is set (as
    .ci/python sets it): then it fails."""
    candidates = [os.environ.get("FLEXARM_BIN")]
    candidates += [str(REPO / "target" / p / "flexarm") for p in ("debug", "release")]
    candidates.append(shutil.which("flexarm"))
    for c in candidates:
        if c and Path(c).is_file() and os.access(c, os.X_OK):
            return Path(c)
    if os.environ.get("FLEXARM_REQUIRE_CLI"):
        pytest.fail("no flexarm binary: set FLEXARM_BIN or build it (cargo build -p flexarm)")
    pytest.skip("no flexarm binary (cargo build -p flexarm, or set FLEXARM_BIN)")


@pytest.fixture(scope="session")
def paper_run():
    """scenes/paper.toml on the linear backend, run once for the session."""
    import flexarm

    return flexarm.run_scene(SCENES / "paper.toml", backend="linear")
