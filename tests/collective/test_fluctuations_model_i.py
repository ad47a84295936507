r"""Number fluctuations of model I (dynsys.collective.fluctuations), measured in runs.

The reference is independent of the code under test: the binomial curve
:math:`\Delta N^2 = \langle N\rangle(1 - p)` of ``N`` independent uniform points, whose slope
over the fitted box sizes is what :math:`\zeta` of a phase without long-range correlations
must give (docs/collective.md, "Model I" table).
"""

from __future__ import annotations

import numpy as np
import pytest

from dynsys.collective import ModelI, simulate
from dynsys.collective.fluctuations import FluctuationScaling, result_fluctuations


def _binomial_zeta(res: FluctuationScaling, n_total: int) -> float:
    """Slope of the binomial curve sqrt(N p (1 - p)) over the fitted sizes of ``res``."""
    p = res.fraction[res.fitted]
    mean = n_total * p
    return float(np.polyfit(np.log(mean), 0.5 * np.log(mean * (1 - p)), 1)[0])


def test_model_i_disordered_phase_follows_the_binomial_slope() -> None:
    r"""Model I, paper parameters, N = 512, rho = 0.0625 (L = 90.5), eta = 3 (paper noise
    convention; the order-disorder threshold is near eta = 0.9), random start: polar order
    near 0 and the headings decorrelate within t ~ 20, so the large boxes see no long-range
    correlation.  Frames 8 apart (the density correlation time, translation-invariant
    measure, is about 7), second half of t = 96: 7 frames.  The default fit
    (14.8 <= l <= 19.8) must give the binomial slope (0.481) within 4 bootstrap error bars.
    Measured at t = 300 with 16 frames 10 apart: zeta = 0.467 +- 0.016.  The Gaussian
    repulsion makes the fluid sub-Poisson (Delta N^2 / binomial = 0.3 for l >= 11), a
    constant factor that leaves the slope alone."""
    model = ModelI(eta=3.0)
    state = model.random_state(512, 0.0625, 2)
    ds = simulate(model, state, 96.0, seed=2, frame_every=8.0)
    assert float(ds["phi_v"].values[ds["time"].values >= 48.0].mean()) < 0.15
    res = result_fluctuations(ds)
    assert res.snapshots == 7 and res.error_method == "bootstrap over snapshots"
    assert 0 < res.zeta_error < 0.05
    assert abs(res.zeta - _binomial_zeta(res, 512)) < 4 * res.zeta_error


@pytest.mark.slow
def test_model_i_ordered_phase_has_giant_number_fluctuations() -> None:
    r"""Model I ordered from disorder, N = 8192, rho = 0.0625 (L = 362), eta = 0.6 (paper
    noise convention): polar order Phi_v passes 0.5 near t = 2200 and is 0.92-0.94 from
    t = 3000 on; after t = 4500, 51 frames 20 apart (docs/collective.md, "Model I").

    Measured over four windows of t = 1000 after ordering (other noise sequences): 0.792,
    0.733, 0.779, 0.738 over 14.1 <= l <= 79.2, mean 0.761 and spread 0.030; the bootstrap
    errors of one window (0.003-0.007) are ten times smaller, the frames being correlated, so
    the spread is the error bar.  References: (i) the binomial slope of N independent uniform
    points over the same boxes (0.494), which a phase without long-range density
    correlations gives (the disordered test above): zeta must exceed it by more than five
    spreads (0.15); (ii) zeta = 0.8 of the Vicsek model's ordered phase (Chate et al., PRE
    77, 046113 (2008)): within 0.12, which holds for the window mean +- 2.7 spreads.  With
    N = 2048 the fit range ends at l = 40, where the local slope is still rising (0.61)."""
    model = ModelI(eta=0.6)
    state = model.random_state(8192, 0.0625, 3)
    simulate(model, state, 4500.0, seed=3)
    ds = simulate(model, state, 1000.0, seed=4, frame_every=20.0)
    assert float(ds["phi_v"].values.min()) > 0.9
    res = result_fluctuations(ds, t_min=0.0)
    assert res.snapshots == 51
    binomial = _binomial_zeta(res, 8192)
    assert abs(binomial - 0.494) < 0.01
    assert res.zeta - binomial > 0.15
    assert abs(res.zeta - 0.8) < 0.12
