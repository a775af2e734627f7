"""Shared fixtures: scenarios shortened where a full 60 s horizon is not the point."""

import pytest

import ppcrl


@pytest.fixture(scope="session")
def paper_result() -> ppcrl.Result:
    return ppcrl.simulate(ppcrl.load_scenario("paper"))
