"""Runs shared by the collective tests."""

from __future__ import annotations

import numpy as np
import pytest

from dynsys.collective import Vicsek


def aligned_vicsek_run(model: Vicsek, n: int, seed: int, relax: int, count: int, every: int):
    """``(positions (count, n, 2), box)``: ``model`` at density 2 from the aligned state
    (random positions, every heading 0), ``relax`` steps, then ``count`` snapshots ``every``
    steps apart, all with ``seed``."""
    state = model.random_state(n, 2.0, seed)
    state.theta[:] = 0.0
    model.advance(state, relax, 1.0, seed)
    out = []
    for _ in range(count):
        model.advance(state, every, 1.0, seed)
        out.append(state.r.copy())
    return np.array(out), state.box


@pytest.fixture(scope="session")
def vicsek_frames():
    """:func:`aligned_vicsek_run`, for tests."""
    return aligned_vicsek_run


@pytest.fixture(scope="session")
def ordered_vicsek_frames():
    """``frames(update) -> (positions (40, N, 2), box)``: the Vicsek model's ordered phase,
    N = 32768 (L = 128), rho = 2, v0 = 0.5, eta = 0.25, angular noise, 2000 relaxation steps
    from the aligned state, 40 snapshots 100 steps apart, seed 7."""

    def frames(update: str):
        return aligned_vicsek_run(Vicsek(eta=0.25, update=update), 32768, 7, 2000, 40, 100)

    return frames
