"""Tanks to the pendulum: closed forms, the sloshing FEM, theta0 geometry, [tank] scenarios, `sloshval tank`."""

import json
import math
import os
import textwrap
import tomllib

import numpy as np
import pytest
from scipy.special import jnp_zeros, jvp

from sloshval.cli import main
from sloshval.inputs.scenario import load_scenario, scenario_from_dict
from sloshval.tank.fem import first_lateral_mode, rectangle_mesh, segment_mesh, segment_mode
from sloshval.tank.geometry import XI_11, Tank, set_tank_value, tank_model, tank_tables, with_tank_value

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ROAD_TANKER = os.path.join(ROOT, "models", "scenarios", "road-tanker.toml")
G = 9.81


# ---------------------------------------------------------------- closed forms

def test_xi_is_the_first_zero_of_the_bessel_derivative():
    assert abs(jvp(1, XI_11)) < 1e-12 and XI_11 == pytest.approx(jnp_zeros(1, 1)[0], rel=1e-15)


@pytest.mark.parametrize("depth, ratio", [(1e-4, 8.0 / math.pi**2), (50.0, None)])
def test_rectangular_closed_form_limits(depth, ratio):
    # shallow: the sloshing mass tends to 8/pi^2 of the liquid (Graham & Rodriguez's model at h/a -> 0);
    # deep: l tends to a/pi (the deep-water pendulum) and the mass to 8 a/(pi^3 h)
    a = 2.0
    model = tank_model(Tank(shape="rectangular", length=a, width=0.5, height=2 * depth, fill_depth=depth))
    if ratio is not None:
        assert model.m / model.m_liquid == pytest.approx(ratio, rel=1e-6)  # the next term is O((h/a)^2) = 3e-9
    else:
        assert model.l == pytest.approx(a / math.pi, rel=1e-12)  # tanh(pi 25) = 1 to rounding
        assert model.m / model.m_liquid == pytest.approx(8 * a / (math.pi**3 * depth), rel=1e-12)
    assert model.m_rigid == pytest.approx(model.m_liquid - model.m)
    assert model.omega1 == pytest.approx(math.sqrt(G / model.l))


def test_upright_cylinder_closed_form_shallow_mass_and_frequency():
    # shallow limit of m1/m_F = 2 tanh(xi h/R)/(xi (xi^2-1) h/R): 2/(xi^2 - 1) = 0.8525
    model = tank_model(Tank(shape="upright-cylinder", radius=1.0, height=1.0, fill_depth=1e-4))
    assert model.m / model.m_liquid == pytest.approx(2.0 / (XI_11**2 - 1.0), rel=1e-6)
    model = tank_model(Tank(shape="upright-cylinder", radius=0.5, height=2.0, fill_depth=1.0))
    assert model.omega1**2 == pytest.approx(G * XI_11 / 0.5 * math.tanh(XI_11 * 2.0), rel=1e-14)
    assert model.m_liquid == pytest.approx(1000.0 * math.pi * 0.25 * 1.0)


# ---------------------------------------------------------------- the FEM

def test_fem_rectangle_converges_at_order_two_to_the_closed_form():
    a, h = 2.0, 1.0
    exact = math.pi / a * math.tanh(math.pi * h / a)
    mass = 8 * a * a * math.tanh(math.pi * h / a) / math.pi**3
    ns = (4, 8, 16)
    modes = [first_lateral_mode(rectangle_mesh(a, h, n)) for n in ns]
    err = [abs(m.kappa - exact) for m in modes]
    order = np.polyfit(np.log([h / n for n in ns]), np.log(err), 1)[0]
    assert abs(order - 2.0) < 0.05  # P1 eigenvalue error O(h^2), nested meshes, smooth mode
    assert all(m.kappa > exact for m in modes)  # conforming FEM: the Rayleigh quotient bounds from above
    assert abs(modes[-1].mass_per_rho - mass) / mass < 3e-3  # O(h^2) as kappa: 2.2e-3 at h = 1/16


def test_fem_mode_is_antisymmetric_and_the_symmetric_mode_has_no_lateral_mass():
    from sloshval.tank.fem import sloshing_modes

    mesh = segment_mesh(0.5, 1.0 / 12)
    first, second = sloshing_modes(mesh, 2)
    x, psi = first.free_surface_x, first.free_surface_psi
    order = np.argsort(x)
    assert np.allclose(psi[order], -psi[order][::-1], atol=2e-2)  # odd in x, up to the mesh's asymmetry
    assert second.mass_per_rho < 1e-3 * first.mass_per_rho  # the symmetric mode moves no liquid sideways


def test_segment_mesh_area_and_free_surface():
    for fill in (0.05, 0.5, 0.9):
        mesh = segment_mesh(fill, 0.02 if fill > 0.05 else 0.005)
        beta = math.acos(1 - 2 * fill)
        exact = beta - math.sin(beta) * math.cos(beta)
        # chords under the arc: the polygon is short by O(h^2) of the area
        assert 0 < exact - mesh.area < 2e-3 * exact
        y = mesh.nodes[mesh.free_surface, 1]
        assert np.allclose(y, 2 * fill - 1, atol=1e-15)
        assert np.all(np.diff(mesh.nodes[mesh.free_surface, 0]) > 0)


def test_segment_mode_richardson_removes_most_of_the_fine_mesh_error():
    # half full, against the published 1.3557 (its rounding, 5e-5, is a sixth of the extrapolated error)
    res = segment_mode(0.5, n=8)
    assert abs(res.kappa - 1.3557) < 0.25 * abs(res.fine.kappa - 1.3557)
    assert res.kappa_error > abs(res.kappa - 1.3557)  # the estimate is on the safe side here


def test_horizontal_cylinder_shallow_pendulum_length_tends_to_the_radius():
    # a thin layer at the bottom of a circular tank swings as a pendulum of length R about the axis
    model = tank_model(Tank(shape="horizontal-cylinder", radius=2.0, length=1.0, fill_ratio=0.05), n=8)
    assert model.l == pytest.approx(2.0, rel=0.05)  # shallow-water correction O(fill ratio): measured 2.1 %


# ---------------------------------------------------------------- theta0 from the clearance

def _volume_below_plane(tank: Tank, t: float, n: int = 1200) -> float:
    """Liquid volume under the plane through the top edge at slope t, by a midpoint grid (independent check)."""
    H = tank.top
    if tank.shape == "rectangular":
        a = tank.length
        x = (np.arange(n) + 0.5) / n * a - a / 2
        z = np.clip(H - (a / 2 - x) * t, 0, H)
        return float(z.sum() * a / n * tank.width)
    R = tank.radius
    x = (np.arange(n) + 0.5) / n * 2 * R - R
    y = (np.arange(n) + 0.5) / n * 2 * R - R
    X, Y = np.meshgrid(x, y)
    inside = X**2 + Y**2 < R * R
    z = np.clip(H - (R - X) * t, 0, H)
    return float((z * inside).sum() * (2 * R / n) ** 2)


@pytest.mark.parametrize("tank", [
    Tank(shape="rectangular", length=2.0, width=1.0, height=1.0, fill_ratio=0.8),
    Tank(shape="rectangular", length=2.0, width=1.0, height=1.0, fill_ratio=0.2),
    Tank(shape="upright-cylinder", radius=1.0, height=1.0, fill_ratio=0.8),
    Tank(shape="upright-cylinder", radius=1.0, height=1.5, fill_ratio=0.2),
], ids=["rect-high", "rect-low", "upright-high", "upright-low"])
def test_theta0_plane_keeps_the_liquid_volume(tank):
    th = tank_model(tank).theta0
    assert 0 < th < math.pi / 2
    v = _volume_below_plane(tank, math.tan(th))
    assert v == pytest.approx(tank.volume, rel=2e-3)  # midpoint grid of 1200 cells: ~1e-3 at the circle's edge


def test_theta0_of_the_horizontal_cylinder_keeps_the_segment_area():
    R, fill = 1.0, 0.8
    th = tank_model(Tank(shape="horizontal-cylinder", radius=R, length=1.0, fill_ratio=fill)).theta0
    assert th == pytest.approx(math.acos(2 * fill - 1))
    # the line through the crown (0, R) tilted by theta0: the disc below it has the liquid's area
    n = 1000
    x = (np.arange(n) + 0.5) / n * 2 * R - R
    X, Y = np.meshgrid(x, x)
    below = (X**2 + Y**2 < R * R) & (Y < R + X * math.tan(th))
    beta = math.acos(1 - 2 * fill)
    assert below.sum() * (2 * R / n) ** 2 == pytest.approx(R * R * (beta - math.sin(beta) * math.cos(beta)),
                                                            rel=3e-3)  # grid of 1000^2 cells


def test_theta0_of_a_half_full_cylinder_is_pi_over_2_and_flagged():
    model = tank_model(Tank(shape="horizontal-cylinder", radius=1.0, length=10.0, fill_ratio=0.5))
    assert model.theta0 == pytest.approx(math.pi / 2) and not model.theta0_usable


# ---------------------------------------------------------------- bad geometry: one line each

RECT = dict(shape="rectangular", length=1.0, width=1.0, height=1.0)
UPRIGHT = dict(shape="upright-cylinder", radius=1.0, height=2.0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(shape="sphere", radius=1.0, fill_ratio=0.5), r"`shape` must be one of .*got 'sphere'"),
    (dict(shape="rectangular", length=-1.0, width=1.0, height=1.0, fill_ratio=0.5), r"`length` must be > 0 m.*-1.0"),
    (dict(shape="upright-cylinder", radius=0.0, height=1.0, fill_ratio=0.5), r"`radius` must be > 0 m.*0.0"),
    (dict(shape="upright-cylinder", radius=1.0, fill_ratio=0.5), r"needs `height`"),
    (dict(shape="horizontal-cylinder", radius=1.0, length=2.0, height=1.0, fill_ratio=0.5),
     r"`height` does not describe a horizontal-cylinder tank .*got height=1.0"),
    (dict(RECT, fill_ratio=1.0), r"`fill_ratio` must lie in \(0, 1\).*1.0"),
    (dict(RECT, fill_ratio=0.0), r"`fill_ratio` must lie in \(0, 1\).*0.0"),
    (dict(RECT, height=2.0, fill_depth=2.0), r"clearance to the top is zero.*2.0"),
    (dict(UPRIGHT, fill_depth=-0.5), r"`fill_depth` must lie in \(0, 2\).*-0.5"),
    (dict(UPRIGHT), r"give one of `fill_ratio`.*or `fill_depth`"),
    (dict(UPRIGHT, fill_ratio=0.5, fill_depth=1.0), r"give one of"),
    (dict(shape="horizontal-cylinder", radius=1.0, length=2.0, fill_ratio=0.97),
     r"horizontal cylinder must lie in \[0.05, 0.95\].*0.97"),
    (dict(RECT, fill_ratio=0.5, density=-5.0), r"`density` must be > 0"),
    (dict(RECT, length=float("nan"), fill_ratio=0.5), r"`length` must be a finite"),
])
def test_bad_geometry_is_one_clear_line(kwargs, match):
    with pytest.raises(ValueError, match=match) as info:
        Tank(**kwargs)
    assert "\n" not in str(info.value)


def test_a_mode_with_no_sloshing_mass_is_refused(monkeypatch):
    import sloshval.tank.fem as fem

    real = fem.segment_mode

    def massless(*args, **kwargs):
        res = real(*args, **kwargs)
        return fem.SegmentResult(kappa=res.kappa, mass_per_rho=0.0, kappa_error=0.0, h=res.h, nodes=res.nodes,
                                 coarse=res.coarse, fine=res.fine)

    monkeypatch.setattr(fem, "segment_mode", massless)
    with pytest.raises(ValueError, match=r"no sloshing mass \(m = 0.0 kg"):
        tank_model(Tank(shape="horizontal-cylinder", radius=1.0, length=1.0, fill_ratio=0.3))


# ---------------------------------------------------------------- [tank] scenarios

BASE = """
    name = "t"
    [tank]
    shape = "rectangular"
    length = 2.0
    width = 1.0
    height = 1.5
    fill_ratio = 0.6
    [rig]
    M_empty = 500.0
    L = 1.2
    k = 60000.0
    beta = 2.0
    n = 4
    delta1 = 0.01
    [run]
    t_end = 5.0
"""


def _data(text=BASE, **edit):
    data = tomllib.loads(textwrap.dedent(text))
    for path, value in edit.items():
        table, key = path.split("__")
        if value is None:
            data[table].pop(key)
        else:
            data.setdefault(table, {})[key] = value
    return data


def test_tank_scenario_gives_the_model_parameters():
    sc = scenario_from_dict(_data())
    model = tank_model(Tank(shape="rectangular", length=2.0, width=1.0, height=1.5, fill_ratio=0.6))
    M = 500.0 + model.m_liquid
    p = sc.params
    assert p.mu == pytest.approx(model.m / M, rel=1e-14)
    assert p.lam == pytest.approx(model.l / 1.2, rel=1e-14)
    assert p.nu == pytest.approx(math.sqrt(p.lam * (60000.0 / (M * 1.2 * G) - 1.0)), rel=1e-14)
    assert (p.beta, p.n, p.theta0) == (pytest.approx(2.0), 4, pytest.approx(model.theta0))
    assert p.delta1 == pytest.approx(0.01) and p.delta2 == 0.0
    assert sc.scale.M == pytest.approx(M) and sc.scale.L == 1.2
    assert sc.summary()["tank"]["model"]["m"] == pytest.approx(model.m)


@pytest.mark.parametrize("edit, match", [
    ({"params__mu": 0.5}, r"\[tank\] and \[params\] together"),
    ({"physical__m": 1.0}, r"\[tank\] and \[physical\] together"),
    ({"scale__M": 2.0}, r"\[tank\] and \[scale\] together"),
    ({"rig__l": 0.5}, r"\[rig\] `l` together with \[tank\]"),
    ({"rig__m": 10.0}, r"\[rig\] `m` together with \[tank\]"),
    ({"rig__mu": 0.3}, r"\[rig\] `mu` together with \[tank\]"),
    ({"rig__M_empty": None}, r"\[rig\] `M_empty` is missing"),
    ({"rig__b": 3.0}, r"give `b` or `beta`, not both"),
    ({"rig__kk": 3.0}, r"\[rig\]: unknown key `kk` \(did you mean `k`\?\)"),
    ({"tank__radius": 1.0}, r"\[tank\]: `radius` does not describe a rectangular tank"),
    ({"tank__fill_ratio": 1.2}, r"\[tank\]: `fill_ratio` must lie in \(0, 1\)"),
    ({"rig__k": 100.0}, r"\[rig\]: `k` must be > M L g"),
])
def test_bad_tank_scenarios(edit, match):
    with pytest.raises(ValueError, match=match) as info:
        scenario_from_dict(_data(**edit))
    assert "\n" not in str(info.value)


def test_rig_without_tank_is_refused():
    data = _data()
    data.pop("tank")
    with pytest.raises(ValueError, match=r"\[rig\] goes with \[tank\]"):
        scenario_from_dict(data)


def test_half_full_cylinder_needs_an_explicit_theta0():
    tank = {"shape": "horizontal-cylinder", "radius": 1.0, "length": 4.0, "fill_ratio": 0.5}
    data = {"name": "t", "tank": tank, "rig": {"M_empty": 1000.0, "L": 1.0, "k": 3e5}, "run": {"t_end": 1.0}}
    with pytest.raises(ValueError, match=r"theta0 = 1.5708 rad >= pi/2 .*give \[tank\] theta0 explicitly"):
        scenario_from_dict(data)
    sc = scenario_from_dict({**data, "tank": {**tank, "theta0": 0.3}})
    assert sc.params.theta0 == 0.3


def test_with_tank_value_rebuilds_like_a_fresh_load():
    sc = scenario_from_dict(_data())
    moved = with_tank_value(sc, "fill_ratio", 0.3)
    fresh = scenario_from_dict(set_tank_value(_data(), "fill_ratio", 0.3))
    # equal to rounding (ARPACK starts from a random vector)
    assert moved.params.mu == pytest.approx(fresh.params.mu, rel=1e-10)
    assert moved.params.lam == pytest.approx(fresh.params.lam, rel=1e-10)
    assert moved.scale.M == pytest.approx(fresh.scale.M, rel=1e-12)
    assert moved.params.mu != sc.params.mu
    depth = with_tank_value(sc, "fill_depth", 0.45)  # replaces the fill ratio in the table
    assert depth.params.mu == pytest.approx(moved.params.mu, rel=1e-12)  # 0.3 * 1.5 m, to rounding
    with pytest.raises(ValueError, match=r"`tank.fill`: unknown \[tank\] key"):
        with_tank_value(sc, "fill", 0.3)


# ---------------------------------------------------------------- the road tanker

def test_road_tanker_scenario_numbers_follow_from_its_sources():
    sc = load_scenario(ROAD_TANKER)
    with open(ROAD_TANKER, "rb") as fh:
        data = tomllib.load(fh)
    model = tank_tables(data).model
    tank = model.tank
    beta = math.acos(1 - 2 * tank.fill_ratio)
    assert (beta - math.sin(beta) * math.cos(beta)) / math.pi == pytest.approx(0.80, abs=5e-5)  # 80 % by volume
    M = data["rig"]["M_empty"] + model.m_liquid
    omega_L = math.sqrt((data["rig"]["k"] - M * 1.0 * G) / (M * 1.0))
    assert omega_L / (2 * math.pi) == pytest.approx(1.5, rel=1e-3)  # the chosen rig frequency
    exc = data["excitation"]
    assert exc["amplitude"] == pytest.approx(0.15 / model.theta0, rel=1e-3)  # 0.15 g over g theta0
    assert exc["duration"] == pytest.approx(2.5 * math.sqrt(G / model.l), rel=1e-3)  # 2.5 s per pulse
    # back in SI, the two pulses move the vehicle sideways by a lane: a (3/8) T^2 (sin^4 averages 3/8)
    a = exc["amplitude"] * G * model.theta0
    T = exc["duration"] / math.sqrt(G / model.l)
    assert a * 3 / 8 * T**2 == pytest.approx(3.5, abs=0.1)
    assert sc.params.theta0 == pytest.approx(model.theta0) and sc.tank is not None


def test_road_tanker_runs_and_the_lane_change_moves_the_liquid():
    from sloshval.engines.registry import run_engine

    sc = load_scenario(ROAD_TANKER).replace(t_end=40.0)  # the lane change and a few sloshing periods
    traj = run_engine("scipy", sc)
    x1 = traj.x[:, 0]
    assert np.all(np.isfinite(x1))
    assert 0.1 < np.max(np.abs(x1)) < 1.0  # sloshes, well short of the wall: 0.15 g tilts the surface 8.5 deg of 60


# ---------------------------------------------------------------- `sloshval tank`

def test_tank_command_json(capsys):
    argv = ["tank", "--shape", "horizontal-cylinder", "--radius", "1", "--length", "10", "--fill-ratio", "0.5",
            "--json"]
    assert main(argv) == 0
    obj = json.loads(capsys.readouterr().out)
    for key in ("m_liquid", "m", "m_rigid", "omega1", "l", "theta0", "theta0_approximation"):
        assert key in obj
    assert obj["m_liquid"] == pytest.approx(1000 * 10 * math.pi / 2)
    assert obj["omega1"] ** 2 == pytest.approx(G * 1.3557, rel=1e-4)  # the published half-full value
    assert obj["l"] == pytest.approx(G / obj["omega1"] ** 2)
    assert obj["m"] + obj["m_rigid"] == pytest.approx(obj["m_liquid"])


@pytest.mark.parametrize("argv, match", [
    (["--shape", "rectangular", "--length", "2", "--width", "1", "--height", "1", "--fill-ratio", "1"],
     "--fill-ratio must lie in (0, 1)"),  # the option the user wrote, not the field behind it
    (["--shape", "upright-cylinder", "--radius", "-1", "--height", "1", "--fill-depth", "0.5"],
     "--radius must be > 0 m"),
])
def test_tank_command_bad_geometry(argv, match, capsys):
    assert main(["tank", *argv]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1


def test_sweep_path_tank_fill_ratio_rebuilds_the_pendulum():
    from sloshval.sweeps.paths import set_value, valid_paths

    sc = load_scenario(ROAD_TANKER)
    assert "tank.fill_ratio" in valid_paths(sc)
    moved = set_value(sc, "tank.fill_ratio", 0.85)
    direct = with_tank_value(sc, "fill_ratio", 0.85).params
    assert moved.params.mu == pytest.approx(direct.mu, rel=1e-10)  # ARPACK's random start: rounding apart
    assert moved.params.lam == pytest.approx(direct.lam, rel=1e-10)
    assert moved.params.theta0 == pytest.approx(math.acos(2 * 0.85 - 1)) and moved.params.mu < sc.params.mu
    with pytest.raises(ValueError, match=r"fill_ratio"):
        set_value(sc, "tank.fill_ratio", 1.2)
