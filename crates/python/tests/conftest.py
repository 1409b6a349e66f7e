import os
import pathlib
import shutil

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def cli():
    """The command line of this checkout: $SUPERTWIST_BIN, else target/{release,debug}."""
    candidates = [os.environ.get("SUPERTWIST_BIN")] + [str(REPO / "target" / p / "supertwist") for p in ("release", "debug")]
    for c in candidates:
        if c and os.access(c, os.X_OK):
            return c
    if os.environ.get("CI"):
        pytest.fail("CI runs the comparison with the command line: set SUPERTWIST_BIN")
    pytest.skip("no supertwist binary built (cargo build --release)")


@pytest.fixture(scope="session")
def repo():
    return REPO
