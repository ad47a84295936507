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

    References: (i) the binomial slope of N independent uniform points over the same boxes
    (0.494), which a phase without long-range density correlations gives (the disordered
    test above): the ordered zeta must exceed it by more than 10 bootstrap error bars;
    (ii) zeta = 0.8 of the Vicsek model's ordered phase (Chate et al., PRE 77, 046113
    (2008)) and of Toner and Tu's theory in 2D: within 0.05, the spread of the Vicsek
    fits over box ranges here (0.808-0.821, docs/collective.md).  Measured (another noise
    sequence): 0.792 +- 0.007 over 14.1 <= l <= 79.2, the local slope 0.80-0.82 for
    25 <= l <= 80; with N = 2048 the fit range ends at l = 40, where the slope is still
    rising (0.61 +- 0.01)."""
    model = ModelI(eta=0.6)
    state = model.random_state(8192, 0.0625, 3)
    simulate(model, state, 4500.0, seed=3)
    ds = simulate(model, state, 1000.0, seed=4, frame_every=20.0)
    assert float(ds["phi_v"].values.min()) > 0.9
    res = result_fluctuations(ds, t_min=0.0)
    assert res.snapshots == 51
    binomial = _binomial_zeta(res, 8192)
    assert abs(binomial - 0.494) < 0.01
    assert res.zeta - binomial > 10 * res.zeta_error
    assert abs(res.zeta - 0.8) < 0.05
