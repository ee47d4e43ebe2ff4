"""Current: uniform and depth profiles (DNV-RP-C205 4.1.4) and the relative velocity a force sees."""

from __future__ import annotations

import math

import jax
import numpy as np
import pytest

from towjax.core.registry import ConfigError
from towjax.environment.config import build_current, check_current
from towjax.physics.current import KNOT, Current, current_velocity, relative_velocity, relative_velocity_ship


def test_uniform_current_is_the_same_at_every_depth():
    c = Current(1.0, math.pi / 2)  # 1 m/s flowing to the east
    v = np.asarray(current_velocity(c, np.array([0.0, 10.0, 1000.0])))
    np.testing.assert_allclose(v, [[0.0, 1.0]] * 3, atol=1e-15)


def test_power_law_and_linear_profiles():
    """Tidal 1/7 power law over d = 40 m: U(20) = U0 0.5^(1/7), zero below the seabed; wind-driven
    linear profile over d0 = 50 m: U(25) = U0 / 2 (DNV-RP-C205 4.1.4; hand values, 1e-12). The
    gradient w.r.t. depth stays finite at the bottom (where the power law's slope is infinite)."""
    tidal = Current(2.0, 0.0, exponent=1 / 7, profile_depth=40.0)
    assert float(current_velocity(tidal, 20.0)[0]) == pytest.approx(2.0 * 0.5 ** (1 / 7), rel=1e-12)
    assert float(current_velocity(tidal, 45.0)[0]) == 0.0
    wind = Current(0.6, 0.0, exponent=1.0, profile_depth=50.0)
    assert float(current_velocity(wind, 25.0)[0]) == pytest.approx(0.3, rel=1e-12)
    grad = jax.grad(lambda z: current_velocity(tidal, z)[0])(40.0)
    assert np.isfinite(float(grad))


def test_side_current_of_seed_001_seen_from_the_tug():
    """Seed 001: 0.5 kn side current flowing from port to starboard. A tug heading north (psi = 0)
    at 3 m/s surge in a current flowing east: through the water u_r = 3 m/s, v_r = -0.5 kn (the water
    comes at it from port, so relative to the water it moves to port). Heading east the same
    current is a following current, u_r = u - 0.5 kn. Exact (1e-12)."""
    c = Current.from_knots_deg(0.5, 90.0)
    assert float(c.speed) == pytest.approx(0.5 * 1852 / 3600, rel=1e-12)
    u_r, v_r = relative_velocity_ship(3.0, 0.0, 0.0, c)
    assert float(u_r) == pytest.approx(3.0, abs=1e-12)
    assert float(v_r) == pytest.approx(-0.5 * KNOT, rel=1e-12)
    u_r, v_r = relative_velocity_ship(3.0, 0.0, math.pi / 2, c)
    assert float(u_r) == pytest.approx(3.0 - 0.5 * KNOT, rel=1e-12)
    assert float(v_r) == pytest.approx(0.0, abs=1e-12)
    rel = relative_velocity(np.array([[1.0, 1.0]]), c)
    np.testing.assert_allclose(np.asarray(rel), [[1.0, 1.0 - 0.5 * KNOT]], rtol=1e-12)


def test_ship_frame_relative_velocity_is_the_rotated_earth_one():
    """Frame invariance: (u_r, v_r) is the earth-frame relative velocity rotated by -psi, for any
    heading (1e-12)."""
    c = Current(0.7, 2.1, exponent=1 / 7, profile_depth=60.0)
    for psi in np.linspace(-3.0, 3.0, 7):
        u, v = 2.0, -0.4
        earth = np.array([u * math.cos(psi) - v * math.sin(psi), u * math.sin(psi) + v * math.cos(psi)])
        rel = np.asarray(relative_velocity(earth, c, 10.0))
        u_r, v_r = relative_velocity_ship(u, v, psi, c, 10.0)
        expected = [rel[0] * math.cos(psi) + rel[1] * math.sin(psi), -rel[0] * math.sin(psi) + rel[1] * math.cos(psi)]
        np.testing.assert_allclose([float(u_r), float(v_r)], expected, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs,field", [({"speed": -1.0, "direction": 0.0}, "speed"), ({"speed": 1.0, "direction": "east"}, "direction")]
)
def test_bad_current_is_an_error_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Current(**kwargs)


def test_current_table():
    """Seed 001's side current from a [current] table; errors all at once, naming field and value."""
    c = build_current({"speed_kn": 0.5, "direction_deg": 90.0})
    np.testing.assert_allclose(np.asarray(current_velocity(c, 30.0)), [0.0, 0.5 * KNOT], atol=1e-15)
    tidal = build_current({"speed_kn": 1.0, "direction_deg": 0.0, "profile": "tidal", "profile_depth_m": 40.0})
    assert float(tidal.exponent) == pytest.approx(1 / 7)
    errors = dict(check_current({"speed_kn": -1.0, "direction_deg": "port", "profile": "tidal", "colour": 2}))
    assert errors["current.speed_kn"] == "must be >= 0, got -1.0"
    assert errors["current.direction_deg"] == "must be a number, got 'port'"
    assert errors["current.colour"].startswith("unknown key")
    assert check_current({"speed_kn": 1.0, "direction_deg": 0.0, "profile": "wind"})[0][0] == "current.profile_depth_m"
    with pytest.raises(ConfigError):
        build_current({"direction_deg": 0.0})
