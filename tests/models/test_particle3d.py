"""The particle in three dimensions: one tensor derivation for every d, the 3D states and
thresholds against continuation and simulation, names and the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import sympy as sp
from click.testing import CliRunner

import dynsys
from dynsys.cli import main
from dynsys.models.particle import PAPER_PARAMS, cartesian_equations, spinning_particle
from dynsys.models.particle.tensor import tensor_equations, tensor_fields
from dynsys.models.particle3d import (
    IC_BOX_NO_SPIN,
    closed_forms3d,
    deformable_particle3d,
    helical_state,
    helix_geometry,
    motionless_state3d,
    particle3d_geometry,
    particle3d_state,
    realspace_trajectory3d,
    reduced_particle3d,
    rotating_state,
    spinning_particle3d,
    straight_state3d,
    thresholds3d,
)
from dynsys.models.particle3d.realspace import measure_helix
from dynsys.models.particle3d.reduced import to_adapted

# kappa, a1, b1 of the paper and a second, unrelated set (B = a1 b1 / (2 kappa) = 0.69)
PARAM_SETS = [{}, {"kappa": 0.7, "a1": -1.2, "b1": -0.8}]


# ------------------------------------------------------------------ one derivation, every d
@pytest.mark.parametrize("spin", [True, False])
def test_d2_is_todays_particle_model(spin):
    """d = 2 of the general derivation: the same symbols and the same expressions as
    dynsys.models.particle.cartesian_equations (exact SymPy equality, not a tolerance)."""
    general, today = tensor_equations(2, spin=spin), cartesian_equations(spin)
    assert list(general) == list(today)
    assert all(sp.expand(general[k] - today[k]) == 0 for k in today)


def test_d2_kernels_and_trajectories_agree_to_rounding():
    """The compiled kernels of the two 2D models give the same rates, and a trajectory at the
    paper's revolution I point (gamma = 1, b3 = 0.5) is the same to rounding."""
    today = spinning_particle(position=False)
    general = dynsys.ODE("general d = 2", list(tensor_equations(2)),
                         list(tensor_equations(2).values()), today.parameters)
    rng = np.random.default_rng(1)
    p = today.param_vector(PAPER_PARAMS)
    for y in rng.uniform(-1, 1, size=(20, 5)):
        a = today.compiled.eval_rhs(0.0, y, p)
        b = general.compiled.eval_rhs(0.0, y, p)
        assert np.allclose(a, b, rtol=1e-14, atol=1e-15)
    y0 = [0.3, 0.1, 0.2, -0.1, 0.5]
    ta = dynsys.integrate(today, y0, (0, 50), PAPER_PARAMS)
    tb = dynsys.integrate(general, y0, (0, 50), PAPER_PARAMS)
    assert np.max(np.abs(ta.y - tb.y)) < 1e-10


def test_c1_term_vanishes_in_2d_only():
    """The paper: c1 (S Omega + Omega S) 'vanishes identically in two dimensions'."""
    assert tensor_equations(2, c1=True) == tensor_equations(2)
    c1 = sp.Symbol("c1", real=True)
    assert any(e.has(c1) for e in tensor_equations(3, c1=True).values())


@pytest.mark.parametrize("d", [3, 4])
def test_rates_keep_the_symmetry_of_the_fields(d):
    f = tensor_fields(d)
    assert f.dS == f.dS.T and sp.expand(f.dS.trace()) == 0
    assert f.dOmega == -f.dOmega.T
    assert len(f.symbols) == d + d * (d + 1) // 2 - 1 + d * (d - 1) // 2


def _rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _pack(v, s, w):
    return np.array([*v, s[0, 0], s[1, 1], s[0, 1], s[0, 2], s[1, 2], *w])


def test_3d_equations_are_rotation_equivariant():
    """F(R x) = R F(x) for random rotations (v, omega vectors, S -> R S R^T): checks the
    epsilon convention of the spin vector and the traceless projections."""
    from dynsys.models.particle3d.equations import cartesian3d_tensors

    m = spinning_particle3d(position=False)
    p = m.param_vector({"gamma": 0.7, "b3": 0.8, "a2": 0.3})
    rng = np.random.default_rng(2)
    for _ in range(5):
        y = rng.uniform(-1, 1, 11)
        v, s, w = cartesian3d_tensors(y)
        rot = _rotation(rng)
        fy = m.compiled.eval_rhs(0.0, y, p)
        frot = m.compiled.eval_rhs(0.0, _pack(rot @ v, rot @ s @ rot.T, rot @ w), p)
        dv, ds, dw = cartesian3d_tensors(fy)
        assert np.allclose(frot, _pack(rot @ dv, rot @ ds @ rot.T, rot @ dw), atol=1e-13)


# ------------------------------------------------------------------ closed forms
@pytest.mark.parametrize("params", PARAM_SETS)
def test_closed_form_states_are_equilibria_of_the_charts(params):
    """Each closed form (derived on the adapted chart) is a zero of the chart it is returned
    in, evaluated by the compiled kernels (a second evaluation path)."""
    th = thresholds3d(params)
    for gamma, state in [(0.5 * th["gamma_rotating"], straight_state3d),
                         (0.5 * (th["gamma_rotating"] + th["gamma_helical"]), rotating_state),
                         (th["gamma_helical"] + 0.5, helical_state)]:
        st = state({**params, "gamma": gamma})
        assert st.exists and st.stable, st.name
        m = reduced_particle3d(st.chart, spin=False)
        rate = m.compiled.eval_rhs(0.0, st.point, m.param_vector({**params, "gamma": gamma}))
        assert np.max(np.abs(rate)) < 1e-12


def test_thresholds_formulas():
    """gamma_rot = kappa^2/(a1 b1) + 2 kappa/3 and gamma_hel = 3 kappa^2/(a1 b1) + kappa,
    the d = 3 form of the paper's eq. (1.7) (2D: + kappa/2)."""
    k, a1, b1 = (sp.Symbol(n, real=True) for n in ("kappa", "a1", "b1"))
    cf = closed_forms3d()
    assert sp.simplify(cf.gamma_rotating - (k**2 / (a1 * b1) + 2 * k / 3)) == 0
    assert sp.simplify(cf.gamma_helical - (3 * k**2 / (a1 * b1) + k)) == 0
    assert thresholds3d() == pytest.approx({"gamma_rotating": 0.5 + 1 / 3,
                                            "gamma_helical": 2.0, "b3_spinning": 0.25},
                                           abs=1e-15)


@pytest.mark.parametrize("params", PARAM_SETS)
def test_thresholds_equal_the_continued_branch_points(params):
    """Straight -> rotating: a branch point of the straight branch in the planar chart;
    rotating -> helical: a branch point of the rotating branch in the adapted chart; both at
    the closed forms to 1e-8 (located by the continuation's own test functions)."""
    th = thresholds3d(params)
    g1, g2 = th["gamma_rotating"], th["gamma_helical"]
    planar = reduced_particle3d("planar", spin=False)
    st = straight_state3d({**params, "gamma": 0.5 * g1})
    br = dynsys.continue_equilibrium(planar, "gamma", 1.5 * g1, start=0.5 * g1,
                                     params=params, x0=st.point[:4])
    bps = [p.param for p in br.special_points if p.type == "branch_point"]
    assert len(bps) == 1 and bps[0] == pytest.approx(g1, abs=1e-8)
    adapted = reduced_particle3d("adapted", spin=False)
    rs = rotating_state({**params, "gamma": 0.5 * (g1 + g2)})
    br = dynsys.continue_equilibrium(adapted, "gamma", 1.5 * g2, start=0.5 * (g1 + g2),
                                     params=params, x0=rs.point)
    bps = [p.param for p in br.special_points if p.type == "branch_point"]
    assert len(bps) == 1 and bps[0] == pytest.approx(g2, abs=1e-8)


def test_motionless_thresholds_equal_continuation_with_spin():
    """With spin, at rest: the deformation mode is born at b3 = kappa/zeta (a Hopf point of the
    planar chart: the deformation turns in the co-moving frame) and a velocity at gamma = 0."""
    planar = reduced_particle3d("planar", spin=True)
    x0 = [0.0, 0.0, 0.0, 0.0, math.sqrt(PAPER_PARAMS["zeta"])]
    br = dynsys.continue_equilibrium(planar, "b3", 0.5, start=0.1, x0=x0,
                                     params={"gamma": -0.5})
    hopf = [p.param for p in br.special_points if p.type == "hopf"]
    assert hopf == [pytest.approx(thresholds3d({"zeta": 2.0})["b3_spinning"], abs=1e-8)]
    # the full 11-dimensional spectrum of the motionless state changes stability there too
    assert motionless_state3d({"gamma": -0.5, "b3": 0.24}).stable
    assert not motionless_state3d({"gamma": -0.5, "b3": 0.26}).stable
    assert not motionless_state3d({"gamma": 0.01, "b3": 0.1}).stable


# ------------------------------------------------------------------ simulation
def _classify(gamma, params=None, n_ics=2):
    m = reduced_particle3d("comoving", spin=False)
    p = {**(params or {}), "gamma": gamma}
    return m, dynsys.classify(m, p, n_ics=n_ics, seed=3, ic_box=IC_BOX_NO_SPIN,
                              transient=600.0, namer=particle3d_state)


def test_closed_form_thresholds_bracket_the_simulated_change_of_state():
    """Classification of simulated trajectories 5 % either side of each threshold."""
    th = thresholds3d()
    for gamma, name in [(0.95 * th["gamma_rotating"], "straight"),
                        (1.05 * th["gamma_rotating"], "rotating"),
                        (0.95 * th["gamma_helical"], "rotating"),
                        (1.05 * th["gamma_helical"], "helical")]:
        _, res = _classify(gamma)
        assert set(res.states) == {name}, (gamma, res.states)


def test_helix_from_real_space_simulation_equals_the_closed_form():
    """The Cartesian 3D model with position, integrated onto the helix: radius, pitch and
    angular velocity measured from positions and velocities (measure_helix) equal the closed
    form to 1e-6 (rtol 1e-11, and the helix attracts at rate 0.32: e^-0.32*1400 ~ 1e-195)."""
    gamma = 2.5
    m = deformable_particle3d(position=True)
    y0 = [0.9, 0.2, 0.1, -0.3, 0.1, 0.1, 0.05, 0.02, 0.0, 0.0, 0.0]
    tr = dynsys.integrate(m, y0, (0.0, 1500.0), {"gamma": gamma}, rtol=1e-11, atol=1e-13,
                          t_eval=np.linspace(1400.0, 1500.0, 2001))
    got = measure_helix(realspace_trajectory3d(m, tr.t, tr.y[0]))
    want = helical_state({"gamma": gamma}).helix
    assert want is not None
    assert got["radius"] == pytest.approx(want.radius, abs=1e-6)
    assert got["pitch"] == pytest.approx(want.pitch, abs=1e-6)
    assert got["angular_velocity"] == pytest.approx(want.angular_velocity, abs=1e-6)
    # the speed is conserved on the helix: |v| = sqrt(gamma - kappa)
    assert np.ptp(np.linalg.norm(tr.y[0, :, :3], axis=1)) < 1e-8


def test_classified_helix_and_its_period():
    """The detected helix (a cycle of the comoving chart) has the closed-form radius and
    pitch, and its period is 2 pi / |w_1| — the twist rate of the adapted frame."""
    gamma = 2.5
    m, res = _classify(gamma, n_ics=1)
    (report,) = res.attractors
    assert report.state == "helical"
    geo = particle3d_geometry(report.attractor, m, m.param_vector({"gamma": gamma}))
    want = helical_state({"gamma": gamma})
    assert geo.radius == pytest.approx(want.helix.radius, abs=1e-6)
    assert geo.pitch == pytest.approx(want.helix.pitch, abs=1e-6)
    w1 = -PAPER_PARAMS["a1"] * want.point[4]
    assert report.attractor.orbit.period == pytest.approx(2 * math.pi / abs(w1), rel=1e-6)
    assert np.allclose(np.abs(to_adapted(report.attractor.point, spin=False)),
                       np.abs(want.point), atol=1e-6)


# ------------------------------------------------------------------ CLI
def _cli(*args):
    return CliRunner().invoke(main, ["classify", *args])


def test_cli_particle3d_deformable_reports_the_helix():
    res = _cli("particle3d_deformable", "--param", "gamma=2.5", "--ics", "2",
               "--transient", "600", "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    want = helical_state({"gamma": 2.5}).helix
    assert out["state"] == "helical"
    for a in out["attractors"]:
        assert a["helix"]["radius"] == pytest.approx(want.radius, abs=1e-6)
        assert a["helix"]["pitch"] == pytest.approx(want.pitch, abs=1e-6)


def test_cli_particle3d_spinning_helix_matches_the_adapted_equilibrium():
    """With spin (documented point gamma = 2.5, c2 = 10, zeta = 0.1): a helix; its radius and
    pitch equal those of the equilibrium of the adapted chart found by Newton from the
    reported point (dynsys.find_equilibria, a second method)."""
    args = ["--param", "gamma=2.5", "--param", "c2=10", "--param", "zeta=0.1"]
    res = _cli("particle3d", *args, "--ics", "2", "--transient", "600", "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert out["state"] == "helical"
    helix = out["attractors"][0]["helix"]
    adapted = reduced_particle3d("adapted", spin=True)
    params = {"gamma": 2.5, "c2": 10.0, "zeta": 0.1}
    guess = to_adapted(np.array(out["attractors"][0]["point"]))
    eq = dynsys.find_equilibria(adapted, params, seeds=guess[None, :])
    pt = np.asarray(eq.equilibria[0].point)
    assert np.max(np.abs(adapted.compiled.eval_rhs(0.0, pt, adapted.param_vector(params)))) < 1e-10
    # the frame's angular velocity, from the adapted chart's observables w_1, w_2, w_3
    obs = dict(zip(adapted.observable_names,
                   adapted.numpy_observables(params)(0.0, pt), strict=True))
    w = [float(obs[k]) for k in ("w_1", "w_2", "w_3")]
    want = helix_geometry(pt[0], w)
    assert helix["radius"] == pytest.approx(want.radius, abs=1e-6)
    assert helix["pitch"] == pytest.approx(want.pitch, abs=1e-6)
    assert abs(helix["handedness"]) == 1


@pytest.mark.parametrize("args", [
    ["particle3d", "--param", "nope=1"],
    ["particle3d", "--gamma", "1"],
    ["particle3d", "--box", "0:1,0:1"],
    ["particle3d_deformable", "--param", "gamma=nan"],
])
def test_cli_particle3d_bad_input_is_one_line_and_exit_2(args):
    res = _cli(*args)
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.startswith("Error")]
    assert len(lines) == 1


def test_rotated_copies_of_the_rotating_state_are_one_attractor():
    """Without spin at gamma = 1.5 (between the closed-form thresholds 0.8333 and 2) every
    initial condition reaches the rotating state, each at its own angle about v (a circle of
    equilibria of the comoving chart). With the chart's canonical form (the adapted chart,
    dynsys.models.particle3d.comoving_symmetry) the copies are one attractor with the whole
    basin, and its canonical point is the closed-form rotating state to 1e-6."""
    from dynsys.models.particle3d import (
        IC_BOX_NO_SPIN,
        comoving_symmetry,
        particle3d_state,
        rotating_state,
        to_adapted,
    )

    m = reduced_particle3d("comoving", spin=False)
    kw = dict(n_ics=6, ic_box=IC_BOX_NO_SPIN, transient=600.0, namer=particle3d_state)
    plain = dynsys.classify(m, {"gamma": 1.5}, **kw)
    merged = dynsys.classify(m, {"gamma": 1.5}, symmetry=comoving_symmetry(spin=False), **kw)
    assert len(plain.attractors) > 1 and {a.state for a in plain.attractors} == {"rotating"}
    (only,) = merged.attractors
    assert only.state == "rotating" and only.basin_fraction == 1.0
    canonical = to_adapted(np.asarray(only.attractor.samples[-1]), spin=False)
    want = np.asarray(rotating_state({"gamma": 1.5}).point)
    assert np.max(np.abs(canonical - want)) < 1e-6
