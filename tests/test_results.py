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
from dynsys.analysis.classification import classify
from dynsys.analysis.equilibria import NONE_FOUND, find_equilibria
from dynsys.analysis.lyapunov import lyapunov_spectrum
from dynsys.analysis.periodic import find_periodic_orbit
from dynsys.analysis.poincare import PoincareMap, orbit_diagram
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
    }


NAMES = ("trajectory", "map_trajectory", "lyapunov", "returns", "equilibria", "equilibrium",
         "periodic", "classification", "attractor", "orbit_diagram")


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
