"""Shared fixtures: the shipped instances, and the benchmark maps beside the project."""

from __future__ import annotations

from pathlib import Path

import pytest

import mrta

ROOT = Path(__file__).resolve().parent.parent  # the project
INSTANCES = ROOT / "instances"
SMALL = sorted((INSTANCES / "small").glob("*.toml"))
PAPER = INSTANCES / "paper" / "li2017-open.toml"
SHARED_MAPS = ROOT.parent / "shared" / "maps"
DATA = Path(__file__).resolve().parent / "data"


def shared_map(name: str) -> Path:
    """A benchmark map from ../shared/maps, or skip: a user's clone has no ../shared."""
    path = SHARED_MAPS / name
    if not path.exists():
        pytest.skip(f"{path} is absent: the benchmark maps live in ../shared/maps beside the "
                    "project, which a plain clone does not have")
    return path


@pytest.fixture(scope="session")
def paper() -> mrta.Instance:
    return mrta.read_instance(PAPER)


@pytest.fixture(scope="session")
def small() -> dict[str, mrta.Instance]:
    return {p.stem: mrta.read_instance(p) for p in SMALL}
