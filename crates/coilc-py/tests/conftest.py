"""Shared paths: the repository root and the Rust tests' fixtures."""

import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
FIXTURES = ROOT / "crates" / "coilc" / "tests" / "fixtures"
EXPERIMENTS = ROOT / "crates" / "coilc" / "experiments"


@pytest.fixture
def root():
    return ROOT
