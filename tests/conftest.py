"""Shared fixtures. The C library comes from ALVAP_LIB (a CMake build tree)
or, by default, from next to the installed harness package."""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.config import load_run_config
from harness.params import load_tuning
from pysim.vehicle import load_vehicle

CASES_DIR = Path(__file__).resolve().parent.parent / "harness" / "data" / "cases"
PAPER_CASES = ("nominal", "gust", "ztheta_p50", "ztheta_m50", "mvz_m25")


@pytest.fixture(scope="session")
def vehicle():
    return load_vehicle()


@pytest.fixture(scope="session")
def tuning():
    return load_tuning()


@pytest.fixture(scope="session")
def lib():
    from harness import clib

    return clib.load()


def case_config(name: str, **changes):
    return load_run_config(CASES_DIR / f"{name}.toml").with_(**changes)


@pytest.fixture(scope="session")
def flights():
    """Every paper case flown with both float C autopilots (cached)."""
    from harness.runner import run_config

    return {(c, ctl): run_config(case_config(c, controller=ctl))
            for c in PAPER_CASES for ctl in ("smc", "gs")}
