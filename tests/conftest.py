"""Shared fixtures. Real data lives in ../shared/data beside the repository; tests that need
it skip cleanly (with the reason printed by ``-ra``) on a clone without it."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings

# CI explores the same examples on every run (a red CI then means a real regression, and the
# failing example reproduces); a developer's run explores new ones each time.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

# The ledger of files camsmooth wrote (which its commands may replace) is kept per test run,
# not in the developer's home.
os.environ["CAMSMOOTH_STATE_DIR"] = tempfile.mkdtemp(prefix="camsmooth-state-")

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data``, or skip the test when this clone has none."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real data not available: {SHARED_DATA} is missing (clone without ../shared)")
    return SHARED_DATA


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):  # noqa: ANN001, ANN201 - pytest's hook signature
    """A traceback on stderr is a bug, even in a test that otherwise passes: camsmooth's
    commands report user mistakes as one line (tests that read stderr themselves check it)."""
    outcome = yield
    report = outcome.get_result()
    if report.when == "call" and report.passed and "Traceback (most recent call last)" in report.capstderr:
        report.outcome = "failed"
        report.longrepr = f"a traceback was printed on stderr:\n{report.capstderr[-2000:]}"
