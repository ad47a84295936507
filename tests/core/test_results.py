"""The result contract of :class:`dynsys.core.results.Result`, for every result type.

Each result comes from a small run (Lorenz, Van der Pol, Hénon); the tests check the common
members (``status``, ``message``, ``success``, ``meta``), the JSON round trip, the recorded
package versions and the :meth:`to_xarray` of the batched results.
"""

from __future__ import annotations

import json
from typing import Any

import numba
import numpy as np
import pytest
import scipy
import sympy
import xarray

import dynsys
from dynsys.analysis.attractors.classification import classify
from dynsys.analysis.attractors.orbit_diagram import orbit_diagram
from dynsys.analysis.lyapunov.spectrum import lyapunov_spectrum
from dynsys.analysis.orbits.equilibria import NONE_FOUND, find_equilibria
from dynsys.analysis.orbits.periodic import find_periodic_orbit
from dynsys.analysis.orbits.poincare import PoincareMap
from dynsys.collective import ModelI, simulate
from dynsys.collective.results import CollectiveResult, load, save
from dynsys.core.model import ODE
from dynsys.core.results import Result, flat_attrs
from dynsys.integration.drivers import integrate, iterate
from dynsys.integration.events import Hyperplane
from dynsys.integration.steps import LEFT_BOUND
from dynsys.models.classic import henon_map, lorenz, van_der_pol

INSTALLED = {"dynsys": dynsys.__version__, "numpy": np.__version__, "scipy": scipy.__version__,
             "numba": numba.__version__, "sympy": sympy.__version__,
             "xarray": xarray.__version__}
#: results whose ``status`` has one code per item of the batch
BATCHED = ("trajectory", "map_trajectory", "lyapunov", "returns", "classification")


@pytest.fixture(scope="module")
def results() -> dict[str, Any]:
    """One result of every type from short runs."""
    vdp, lor, henon = van_der_pol(), lorenz(), henon_map()
    eqs = find_equilibria(lor, n_seeds=32, box=[(-10.0, 10.0), (-10.0, 10.0), (0.0, 30.0)])
    cls = classify(vdp, n_ics=2, transient=50.0)
    return {
        "trajectory": integrate(lor, [[1.0, 1.0, 1.0], [2.0, 0.0, 1.0]], (0.0, 1.0),
                                t_eval=np.linspace(0.0, 1.0, 11)),
        # the second orbit of the Hénon map escapes: a failed item in the batch
        "map_trajectory": iterate(henon, [[0.1, 0.1], [5.0, 5.0]], 20, bound=1e3),
        "lyapunov": lyapunov_spectrum(henon, [[0.1, 0.1], [0.0, 0.2]], T=400, transient=100),
        "returns": PoincareMap(vdp, Hyperplane("v", 0.0, direction=-1)).crossings(
            np.array([[2.0, 0.0], [1.0, 0.0]]), 4),
        "equilibria": eqs,
        "equilibrium": eqs[0],
        "periodic": find_periodic_orbit(vdp, [2.0, 0.0], period=6.5),
        "classification": cls,
        "attractor": cls.attractors[0].attractor,
        "orbit_diagram": orbit_diagram(henon, "a", [1.0, 1.2], [0.1, 0.1], n_transient=50,
                                       n_keep=10),
        "collective": simulate(ModelI(eta=0.6), ModelI(eta=0.6).random_state(16, 0.0625, 3),
                               0.5, seed=4, record_every=0.1),
    }


NAMES = ("trajectory", "map_trajectory", "lyapunov", "returns", "equilibria", "equilibrium",
         "periodic", "classification", "attractor", "orbit_diagram", "collective")


@pytest.mark.parametrize("name", NAMES)
def test_common_contract(results: dict[str, Any], name: str) -> None:
    r = results[name]
    assert isinstance(r, Result)
    d = r.to_dict()
    back = json.loads(json.dumps(d, allow_nan=False))
    assert set(back) == set(d) and {"status", "message", "success", "meta"} <= set(d)
    assert json.loads(r.to_json()) == back
    assert r.meta["versions"] == INSTALLED and isinstance(r.meta["method"], str)
    status = np.asarray(r.status)
    assert np.issubdtype(status.dtype, np.integer)
    np.testing.assert_array_equal(r.success, status >= 0)
    assert back["success"] == (status >= 0).tolist()
    if name in BATCHED:
        assert status.ndim == 1 and len(r.message) == status.size
        assert all(isinstance(m, str) for m in r.message)
    else:
        assert status.ndim == 0 and isinstance(r.success, bool) and isinstance(r.message, str)


def test_failures_are_negative_status(results: dict[str, Any]) -> None:
    tr = results["map_trajectory"]
    assert tr.status.tolist() == [0, LEFT_BOUND] and tr.success.tolist() == [True, False]
    x = sympy.Symbol("x", real=True)
    none = find_equilibria(ODE("no_root", [x], [1 + x**2]), n_seeds=4)
    assert none.status == NONE_FOUND and not none.success and len(none) == 0
    orbit = find_periodic_orbit(henon_map(), [50.0, 50.0], period=3, max_iter=3)
    assert orbit.status < 0 and not orbit.success


def test_flat_attrs_are_netcdf_types(results: dict[str, Any]) -> None:
    attrs = flat_attrs(results["trajectory"].meta)
    assert all(isinstance(v, str | int | float) for v in attrs.values())
    assert {f"{k}_version": v for k, v in INSTALLED.items()}.items() <= attrs.items()
    assert json.loads(attrs["t_span"]) == [0.0, 1.0]


def test_trajectory_to_xarray(results: dict[str, Any]) -> None:
    tr = results["trajectory"]
    ds = tr.to_xarray()
    assert dict(ds.sizes) == {"ic": 2, "time": 11, "state": 3, "param": 3}
    np.testing.assert_array_equal(ds["y"].values, tr.y)
    np.testing.assert_array_equal(ds["status"].values, tr.status)
    np.testing.assert_array_equal(ds["time"].values, tr.t)
    assert ds.attrs["numpy_version"] == np.__version__


def test_lyapunov_to_xarray(results: dict[str, Any]) -> None:
    res = results["lyapunov"]
    ds = res.to_xarray()
    n_run = res.t_running.size
    assert dict(ds.sizes) == {"ic": 2, "exponent": 2, "time": n_run, "state": 2, "param": 2}
    assert ds["running"].dims == ("ic", "time", "exponent")
    np.testing.assert_array_equal(ds["exponents"].values, res.exponents)
    np.testing.assert_array_equal(ds["error"].values, res.error)
    np.testing.assert_array_equal(ds["running"].values, res.running)
    np.testing.assert_array_equal(ds["kaplan_yorke"].values, res.kaplan_yorke)
    np.testing.assert_array_equal(ds["params"].values, res.params)
    assert "return_time" not in ds


def test_returns_to_xarray(results: dict[str, Any]) -> None:
    ret = results["returns"]
    ds = ret.to_xarray()
    assert dict(ds.sizes) == {"ic": 2, "crossing": 4, "state": 2}
    assert list(ds["state"].values) == ["x", "v"]
    np.testing.assert_array_equal(ds["t"].values, ret.t)
    np.testing.assert_array_equal(ds["y"].values, ret.y)
    np.testing.assert_array_equal(ds["count"].values, ret.count)
    assert ret.success.all() and ret.count.tolist() == [4, 4]


def test_equilibria_to_xarray(results: dict[str, Any]) -> None:
    res = results["equilibria"]
    ds = res.to_xarray()
    assert len(res) == 3 and dict(ds.sizes) == {"equilibrium": 3, "state": 3, "eigen": 3}
    np.testing.assert_array_equal(ds["point"].values, [e.point for e in res])
    np.testing.assert_array_equal(ds["eigenvalues"].values, [e.eigenvalues for e in res])
    assert ds["type"].values.tolist() == [e.type for e in res]
    assert ds["n_hits"].values.tolist() == [e.n_hits for e in res]


def test_classification_to_xarray(results: dict[str, Any]) -> None:
    c = results["classification"]
    ds = c.to_xarray()
    assert dict(ds.sizes) == {"ic": 2, "state": 2}
    np.testing.assert_array_equal(ds["y0"].values, c.initial_conditions)
    assert ds["name"].values.tolist() == ["periodic_1", "periodic_1"]
    np.testing.assert_array_equal(ds["status"].values, c.status)


def test_periodic_orbit_to_xarray(results: dict[str, Any]) -> None:
    """Van der Pol (mu = 1): the limit cycle's period is 6.663286859323 (the reference value
    of notes/issue-8-interfaces.md, from Sprott's and the shooting of dynsys at tolerance
    1e-12); the trivial Floquet multiplier is exactly 1 in theory.  Shooting at its default
    tol = 1e-10 gives the period to ~1e-9 and the trivial multiplier to ~1e-7 (rounding of
    the monodromy matrix at rtol 1e-9), so 1e-7 and 1e-6 are the stated bounds."""
    orbit = results["periodic"]
    ds = orbit.to_xarray()
    assert list(ds["state"].values) == ["x", "v"]
    np.testing.assert_array_equal(ds["point"].values, orbit.point)
    assert float(ds["period"]) == pytest.approx(6.663286859323, abs=1e-7)
    mu = ds["multipliers"].values
    assert np.iscomplexobj(mu) and np.min(np.abs(mu - 1.0)) < 1e-6
    # the other multiplier is exp(int_0^T tr J dt) < 1 (a stable cycle): its log over T is the
    # non-zero exponent, which the dataset stores, and the trivial exponent is exactly 0
    lam = ds["lyapunov"].values
    assert lam[0] == 0.0 and lam[1] == pytest.approx(np.log(np.min(np.abs(mu))) / 6.663286859323,
                                                     rel=1e-6)
    assert int(ds["status"]) == 0 and str(ds["stability"].values) == orbit.stability
    assert ds.attrs["model"] == van_der_pol().name
    assert json.loads(ds.attrs["state_names"]) == ["x", "v"]


def test_equilibrium_to_xarray(results: dict[str, Any]) -> None:
    """A Lorenz equilibrium (sigma, rho, beta = 10, 28, 8/3): the origin or
    C± = (±sqrt(beta (rho - 1)), ±sqrt(beta (rho - 1)), rho - 1); its eigenvalues and
    eigenvectors are checked against the Jacobian written out by hand (J v = lambda v to
    rounding, 1e-9 for entries of order 30)."""
    eq = results["equilibrium"]
    ds = eq.to_xarray()
    s, r, b = 10.0, 28.0, 8.0 / 3.0
    x, y, z = ds["point"].values
    c = np.sqrt(b * (r - 1))
    assert list(ds["state"].values) == ["x", "y", "z"]
    assert any(np.allclose([x, y, z], p, atol=1e-9)
               for p in ([0, 0, 0], [c, c, r - 1], [-c, -c, r - 1]))
    jac = np.array([[-s, s, 0.0], [r - z, -1.0, -x], [y, x, -b]])
    lam, vec = ds["eigenvalues"].values, ds["eigenvectors"].values
    assert vec.shape == (3, 3) and ds["eigenvectors"].dims == ("state", "eigen")
    np.testing.assert_allclose(jac @ vec, vec * lam[None, :], atol=1e-9)
    np.testing.assert_allclose(np.sort(lam.real), np.sort(np.linalg.eigvals(jac).real),
                               atol=1e-9)
    assert str(ds["type"].values) == eq.type and bool(ds["stable"]) == eq.stable
    np.testing.assert_array_equal(ds["lyapunov"].values, eq.lyapunov)


def test_collective_result_contract(results: dict[str, Any], tmp_path: Any) -> None:
    """A model-I run as a Result: the Dataset is what to_xarray returns, the Dataset's
    provenance is in meta (parameters from the model itself, seed, dt, steps), to_dict holds
    the recorded series, plot draws them, and save/load round-trip the same numbers."""
    res = results["collective"]
    model = ModelI(eta=0.6)
    assert isinstance(res, CollectiveResult)
    ds = res.to_xarray()
    assert isinstance(ds, xarray.Dataset) and res["phi"] is not None
    np.testing.assert_array_equal(res["phi"].values, ds["phi"].values)
    assert "r" in res and res.attrs["seed"] == 4 and res.sizes["time"] == 6
    assert res.meta["params"] == json.loads(json.dumps(model.to_dict()))
    assert res.meta["seed"] == 4 and res.meta["dt"] == 0.01 and res.meta["steps"] == 50
    assert res.meta["method"].startswith("explicit Euler-Maruyama")
    assert res.status == 0 and res.success and "16" in res.message
    d = res.to_dict()
    assert d["series"]["phi"]["dim"] == "time"
    np.testing.assert_array_equal(d["series"]["phi"]["values"], ds["phi"].values)
    np.testing.assert_array_equal(d["coords"]["time"], np.arange(0, 51, 10) * 0.01)  # step * dt
    assert "r" not in d["series"]  # snapshots stay in the Dataset
    ax = res.plot(["phi", "phi_v"])
    drawn = {line.get_label(): line.get_ydata() for line in ax.get_lines()}
    np.testing.assert_array_equal(drawn["phi"], ds["phi"].values)
    np.testing.assert_array_equal(drawn["phi_v"], ds["phi_v"].values)
    back = load(save(res, tmp_path / "run.nc"))
    assert isinstance(back, CollectiveResult) and back.meta["seed"] == 4
    xarray.testing.assert_identical(back.to_xarray(), ds)
