"""One synthetic memory, fitted once by each engine, shared by the placement tests."""
from __future__ import annotations

import numpy as np
import pytest

from reasoner.placement import fit_placements
from reasoner.placement.synthetic import make_memory


@pytest.fixture(scope="session")
def memory():
    return make_memory(seed=0)


@pytest.fixture(scope="session")
def samples(memory) -> dict[str, np.ndarray]:
    return {c: m.points for c, m in memory.items()}


@pytest.fixture(scope="session")
def fits(samples):
    """Both engines on the same memory: {"fast": {...}, "sklearn": {...}}."""
    return {engine: fit_placements(samples, engine=engine, seed=0) for engine in ("fast", "sklearn")}
