"""Seed 001's barge with captive-test hull derivatives (issue 26, ``barge.hull_model = "captive_2Bs"``
| ``"captive_2B"``): the derivatives of Fitriadhy & Yasukawa's (2011, Table 2) barge with skegs
("2Bs") and bare ("2B"), seed 000's presets, on seed 001's barge (docs/yoon_kim_2012.md, "The
option barge.hull_model = captive_2Bs").

The default tests build the option's ``Hull`` alone (``entry._barge_captive``, no radiation fit:
under a second) and check it against seed 000's set; the course change is behind ``slow``.
Reference numbers are copied here with their source.
"""

from __future__ import annotations

from types import SimpleNamespace

import jax
import numpy as np
import pytest

import towjax.systems.tug_towline_barge.presets as seed000
from towjax.core import registry
from towjax.hydro.database import load as load_database
from towjax.physics.hull_mmg import DERIVATIVE_NAMES

RHO = 1025.0
# seed 001's Table 1 barge: L 48 m, B 15 m, d 1 m, 626.4 t; its resistance coefficient (an assumption
# of towjax/systems/yoon_kim_2012/yoon_kim_2012.toml) and k_zz / L
L2, B2, D2, MASS2, XUU2, KZZ2 = 48.0, 15.0, 1.0, 626.4e3, -0.047, 0.25
# Fitriadhy & Yasukawa (2011), Table 2: course-stability index C of the barges 2Bs and 2B
TABLE2_C = {"2Bs": 0.023, "2B": -0.251}


def entry():
    return registry.get("yoon_kim_2012").configuration


def config(**sections):
    cfg = {k: dict(v) if isinstance(v, dict) else v for k, v in entry().defaults.items()}
    for section, table in sections.items():
        cfg[section] = {**cfg.get(section, {}), **table}
    return cfg


@pytest.fixture(scope="module")
def dims():
    """The barge's dimensions as ``entry.build_system`` gives them to ``_barge_captive`` (the
    database's lowest-frequency added masses)."""
    return {"L": L2, "B": B2, "d": D2, "mass": MASS2, "a0": np.asarray(load_database("barge_yoon_kim").added_mass)[0]}


def _captive(model, dims):
    from towjax.systems.yoon_kim_2012.entry import _barge_captive

    return _barge_captive({"hull_model": model, "resistance_coefficient": XUU2}, dims, RHO, KZZ2)


def _system(hull, dims):
    """The parts of a ``YoonKimTow`` that ``model.barge_hull_forces`` and
    ``diagnosis.barge_linear_derivatives`` read."""
    barge = SimpleNamespace(hull=hull, captive=hull, crossflow=None, mass=np.asarray(MASS2),
                            added_mass_surge=np.asarray(dims["a0"][0, 0]))  # fmt: skip
    return SimpleNamespace(rho=np.asarray(RHO), barge=barge)


@pytest.mark.parametrize(("model", "preset"), [("captive_2Bs", "2Bs"), ("captive_2B", "2B")])
def test_the_captive_option_carries_seed_000s_derivatives_on_seed_001s_barge(model, preset, dims):
    """Every sway, yaw and drift/yaw surge derivative is seed 000's Table 2 value as the package's
    presets give it (v-form, the same primes: no conversion); X'_uu is seed 001's resistance (the
    straight run unchanged); the dimensions and primed masses are seed 001's barge's."""
    hull = _captive(model, dims)
    table2 = seed000.hull_fields("barge", preset)
    for name in DERIVATIVE_NAMES:
        if name not in ("Xuu", "mx", "my", "Jz"):
            assert float(getattr(hull, name)) == table2[name], name
    assert float(hull.Xuu) == XUU2
    assert (float(hull.length), float(hull.breadth), float(hull.draft)) == (L2, B2, D2)
    assert float(hull.volume) == pytest.approx(MASS2 / RHO, rel=1e-12)
    half = 0.5 * RHO * L2 * L2 * D2
    assert float(hull.mx) == pytest.approx(dims["a0"][0, 0] / half, rel=1e-12)
    assert float(hull.my) == pytest.approx(dims["a0"][1, 1] / half, rel=1e-12)
    assert _captive("kijima", dims) is None and _captive("crossflow", dims) is None


def test_the_default_barge_is_2bs_and_an_unset_model_means_the_default(dims):
    """Issue 26's model choice: the system's default barge carries 2Bs's captive derivatives (the
    registry's defaults, and a [barge] table that leaves hull_model out); "kijima", the paper's
    formulae, stays selectable and builds no captive hull."""
    from towjax.systems.yoon_kim_2012.entry import DEFAULT_BARGE_HULL_MODEL, _barge_captive

    assert DEFAULT_BARGE_HULL_MODEL == "captive_2Bs" == entry().defaults["barge"]["hull_model"]
    unset = _barge_captive({"resistance_coefficient": XUU2}, dims, RHO, KZZ2)
    assert float(unset.Nr) == seed000.hull_fields("barge", "2Bs")["Nr"] == float(_captive("captive_2Bs", dims).Nr)
    assert entry().check(config(barge={"hull_model": "kijima"})) == []


def test_table2s_values_of_2bs_as_copied():
    """Spot values of Fitriadhy & Yasukawa (2011), Table 2, barge 2Bs, copied here from the paper's
    table: the presets the option reads are that table."""
    t = seed000.hull_fields("barge", "2Bs")
    assert (t["Yv"], t["Yr"], t["Nv"], t["Nr"]) == (-0.4373, 0.1355, -0.0491, -0.0742)


@pytest.mark.parametrize(("model", "preset"), [("captive_2Bs", "2Bs"), ("captive_2B", "2B")])
def test_the_barges_hull_force_is_table_2s_in_primed_v_form(model, preset, dims):
    """The primed-coordinate conversion checked through the force the coupled model uses
    (``model.barge_hull_forces``): at straight running (2 m/s) dY/dv / ((1/2) rho L d U) = Y'v,
    dY/d(rL) = Y'r, and the moments by (1/2) rho L^2 d U, are Table 2's on L = 48 m, d = 1 m
    (``diagnosis.barge_linear_derivatives``). Signs: a drift to starboard (v > 0) meets a sway force
    to port, a yaw rate to starboard a moment to port (damping), as with Kijima's barge."""
    from towjax.systems.yoon_kim_2012.diagnosis import barge_linear_derivatives
    from towjax.systems.yoon_kim_2012.model import barge_hull_forces

    system = _system(_captive(model, dims), dims)
    lin = barge_linear_derivatives(system)
    t = seed000.hull_fields("barge", preset)
    for k in ("Yv", "Yr", "Nv", "Nr"):
        assert lin[k] == pytest.approx(t[k], rel=1e-9, abs=1e-12), k
    _, Y, _ = barge_hull_forces(system.barge, RHO, 2.0, 0.1, 0.0)
    _, _, N = barge_hull_forces(system.barge, RHO, 2.0, 0.0, 0.01)
    assert float(Y) < 0.0 and float(N) < 0.0
    X0 = barge_hull_forces(system.barge, RHO, 2.0, 0.0, 0.0)[0]
    assert float(X0) == pytest.approx(0.5 * RHO * L2 * D2 * XUU2 * 4.0, rel=1e-9)


@pytest.mark.parametrize("preset", ["2Bs", "2B"])
def test_the_course_stability_index_is_table_2s_on_seed_000s_own_barge(preset):
    """The index's form C = N'r / (Y'r - m' - m'_x) - N'v / Y'v reproduces Table 2's C of the
    barge the derivatives come from (2Bs 0.023, 2B -0.251), the check of the derivatives' form."""
    c = float(seed000.make_hull(seed000.hull_fields("barge", preset)).course_stability_index())
    assert c == pytest.approx(TABLE2_C[preset], abs=1.5e-3)


def test_on_seed_001s_barge_2bs_is_course_stable_and_kijimas_is_not(dims):
    """Seed 001's barge (m' = 0.530, the database's m'_x 0.043): with 2Bs's derivatives C = +0.057
    (stable on course, N'r = -0.0742), with 2B's C = -0.242, with Kijima's formulae C = -0.043
    (N'r = -0.021: unstable); numbers of docs/yoon_kim_2012.md's table."""
    from towjax.physics.hull_kijima import kijima_hull
    from towjax.systems.yoon_kim_2012.diagnosis import barge_linear_derivatives

    c = {m: barge_linear_derivatives(_system(_captive(m, dims), dims))["C"] for m in ("captive_2Bs", "captive_2B")}
    assert c["captive_2Bs"] == pytest.approx(0.0573, abs=5e-4)
    assert c["captive_2B"] == pytest.approx(-0.2421, abs=5e-4)
    mx_prime = dims["a0"][0, 0] / (0.5 * RHO * L2 * L2 * D2)
    kijima = jax.tree.map(np.asarray, kijima_hull(L2, B2, D2, MASS2 / RHO, XUU2, mx_prime))
    system = _system(kijima, dims)
    system.barge.captive = None
    ck = barge_linear_derivatives(system)["C"]
    assert ck == pytest.approx(-0.0432, abs=5e-4)
    assert c["captive_2Bs"] > 0.0 > ck > c["captive_2B"]


@pytest.mark.parametrize(
    ("barge", "path", "value"),
    [
        ({"hull_model": "captive_2Bs", "crossflow_cd": 1.0}, "barge.crossflow_cd", "1.0"),
        ({"hull_model": "captive_2B", "crossflow_cd": 0.5}, "barge.crossflow_cd", "0.5"),
        ({"hull_model": "captive_2C"}, "barge.hull_model", "captive_2C"),
        ({"hull_model": "2Bs"}, "barge.hull_model", "2Bs"),
    ],
)
def test_the_schema_refuses_bad_captive_combinations(barge, path, value):
    """A cross-flow C_D with a captive hull (it has no cross-flow drag) or an unknown model is
    refused, naming the field and the value; the two captive models alone are accepted."""
    [(p, message)] = entry().check(config(barge=barge))
    assert p == path and value in message, (p, message)


@pytest.mark.parametrize("model", ["captive_2Bs", "captive_2B"])
def test_the_schema_accepts_the_captive_models(model):
    assert entry().check(config(barge={"hull_model": model})) == []


# the 45 deg port course change with the captive barges (slow) is in test_yoon_kim.py, beside the
# cross-flow barge's, on one fixture (Kijima's row computed once)
