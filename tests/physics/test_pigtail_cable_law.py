"""The pigtail's cable law (``towjax.physics.pigtail_spring_damper``, issue 24): the elastic
parabolic cable's chord-tension relation c(H) = l / (1 + (q l)^2 / (24 H^2)) + H l / EA solved
for H, against its own definition, Irvine's linear stiffness (its tangent), finite differences,
and, in the towfish system, a static trim that exists and is unique for long pigtails, where the
linear law's is not."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from towjax.physics.pigtail_spring_damper import cable_chord_tension, cable_spring_force, irvine_stiffness

L, Q, EA = 50.0, 4.0, 1.0e6  # the seed's pigtail: length [m], normal load [N/m], axial stiffness [N]


def chord_of(H: float, l: float = L, q: float = Q, ea: float = EA) -> float:
    """The law's definition, c(H) [m]."""
    return l / (1.0 + (q * l) ** 2 / (24.0 * H**2)) + H * l / ea


@pytest.mark.parametrize("H", [0.5, 5.0, 28.0, 115.0, 1.0e3, 1.0e5, 5.0e5])
def test_the_tension_solves_the_chord_relation(H):
    """H(c(H)) = H from the slack cable (0.5 N: chord 0.5 % of l) through the taut cable to a
    stretch of 50 % (5e5 N): relative 1e-10 (the Newton iterations converge to round-off)."""
    c = chord_of(H)
    got, _ = cable_chord_tension(c, L, Q, EA)
    assert float(got) == pytest.approx(H, rel=1e-10)


def test_the_tension_rises_with_the_chord_and_never_pushes():
    """H(c) is zero at no chord, positive and increasing beyond (a sagging cable carries less the
    more it sags, and nothing when slack); without normal load the cable is straight: slack
    (H = 0) short of its length and EA (c / l - 1) beyond."""
    c = jnp.linspace(1e-6, 1.2 * L, 400)
    H = jax.vmap(lambda x: cable_chord_tension(x, L, Q, EA)[0])(c)
    assert bool(jnp.all(H >= 0.0)) and bool(jnp.all(jnp.diff(H) > 0.0))
    slack, _ = cable_chord_tension(0.9 * L, L, 0.0, EA)
    taut, k = cable_chord_tension(1.01 * L, L, 0.0, EA)
    assert float(slack) < 1e-9
    assert float(taut) == pytest.approx(EA * 0.01, rel=1e-9) and float(k) == pytest.approx(EA / L, rel=1e-9)
    # the force on end a points to end b, whatever the chord: a cable pulls, never pushes
    a, b = jnp.zeros(3), jnp.array([-3.0, 0.0, -1.0])
    for closing in (0.0, 2.0, 50.0):  # ends approaching each other fast: the damping would push
        f = cable_spring_force(a, jnp.zeros(3), b, closing * (a - b), L, Q, EA, 0.1, 100.0)
        assert float(f @ (b - a)) >= 0.0


@pytest.mark.parametrize("sag", [0.02, 0.1])
def test_its_tangent_is_irvines_linear_stiffness_at_small_sag(sag):
    """The local stiffness dH/dc at the chord of tension H is Irvine's 1 / (q^2 l^3 / (12 H^3) +
    l / EA), the linear law's k: the two differ by the factor (H^2 / (H^2 + a))^2 = 1 - (q l / H)^2
    / 12 + ... on the sag term, so by 3.3e-5 at q l / H = 0.02 and 8.3e-4 at 0.1 (tolerance 1.2
    times that)."""
    H = Q * L / sag
    _, k = cable_chord_tension(chord_of(H), L, Q, EA)
    k_irvine = float(irvine_stiffness(L, H, Q, EA))
    assert float(k) == pytest.approx(k_irvine, rel=1.2 * sag**2 / 12.0)


def test_the_gradients_are_the_implicit_functions():
    """d H / d (c, l, q, EA) by autodiff (the implicit function theorem on the stopped root)
    against central differences, at the seed's pigtail on a 40 m chord: relative 1e-6."""

    def H(p):
        return cable_chord_tension(p[0], p[1], p[2], p[3])[0]

    p = jnp.array([40.0, L, Q, EA])
    g = np.asarray(jax.grad(H)(p))
    for i in range(4):
        h = 1e-5 * float(p[i])
        e = jnp.zeros(4).at[i].set(h)
        fd = (float(H(p + e)) - float(H(p - e))) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=1e-6, abs=1e-12 * abs(fd) + 1e-15)


# -- in the towfish system -------------------------------------------------------------------------


def _trim(length: float, speed: float, law: str, guess_deg: float | None = None):
    """(nose - depressor (3,) NED [m], residual) of the trimmed tow on the 250 m catenary."""
    from towjax.physics.rigid_body_6dof import body_to_inertial
    from towjax.systems.towfish_two_stage import build

    cfg = build.merged({"pigtail": {"length_m": length, "law": law},
                        "tow": {"speed_mps": speed, "catenary_length_m": 250.0}})  # fmt: skip
    system = build.parameters(cfg, 0)
    z0 = build._guess(system)
    if guess_deg is not None:  # the towfish on a chord of 0.8 l, guess_deg above the horizontal
        up = np.radians(guess_deg)
        z0[3:6] = z0[6:9] + 0.8 * length * np.array([-np.cos(up), 0.0, -np.sin(up)])
    z, res = build._newton(system, jnp.asarray(z0), "planes")
    y = build._state(system, z, "planes")
    nose = np.asarray(y["fish"]["position"]) + np.asarray(body_to_inertial(y["fish"]["euler"])) @ np.asarray(
        system.hull.tow_point)  # fmt: skip
    return nose - np.asarray(y["depressor"]["position"]), float(res)


@pytest.mark.parametrize("speed", [1.0, 3.0])
def test_the_cable_laws_trim_is_unique_and_streams_further_behind_the_longer_the_pigtail(speed):
    """Trimmed tow, 250 m catenary: with the cable law the static solve converges (residual below
    1e-10) to the same trim from chords 60, 20 and -5 deg above the horizontal (to 1 mm), the
    towfish behind and above the depressor; the chord grows with the pigtail (50, 75, 100 m:
    measured 39/54/69 m at 1 m/s, 48/73/97 m at 3 m/s) and stays above 0.6 l (the linear law's
    75 m pigtail had a 25 m chord at 1 m/s, a third of its length, shorter than the 50 m one's)."""
    chords = []
    for length in (50.0, 75.0, 100.0):
        rels = []
        for g in (60.0, 20.0, -5.0):
            rel, res = _trim(length, speed, "cable", g)
            assert res < 1e-10
            rels.append(rel)
        assert np.max(np.abs(np.asarray(rels) - rels[1])) < 1e-3
        assert rels[1][0] < 0.0 and rels[1][2] < 0.0  # behind (x aft) and above (z up) the depressor
        chords.append(float(np.linalg.norm(rels[1])))
    assert chords[0] < chords[1] < chords[2]
    assert min(c / l for c, l in zip(chords, (50.0, 75.0, 100.0), strict=True)) > 0.6


def test_a_case_without_a_static_trim_is_refused_naming_the_pigtail():
    """The linear law on a 100 m pigtail at 2 m/s (rest length -35 m, stiffness 1.1 N/m: its
    linearisation at 115 N far from the pull of ~57 N) has no trim: the case is refused with an
    error naming pigtail.length_m and its value and pointing to the cable law; the cable law builds
    it."""
    from towjax.core import ConfigError
    from towjax.systems.towfish_two_stage import build

    cfg = build.merged({"pigtail": {"length_m": 100.0}, "tow": {"catenary_length_m": 250.0}})
    with pytest.raises(ConfigError) as e:
        build.build_case(cfg)
    text = str(e.value)
    assert "pigtail.length_m" in text and "100.0" in text and 'law = "cable"' in text
    cfg["pigtail"]["law"] = "cable"
    cfg["simulation"]["t_end_s"] = 1.0
    case = build.build_case(cfg)
    assert case.system.pigtail_law == "cable"


def test_the_law_is_checked_and_the_sag_rule_binds_the_linear_law_only():
    """A law other than "linear" or "cable" is refused naming pigtail.law and the value; a 300 m
    pigtail's sag parameter q l / H = 10.4 (beyond the linear law's 10) is refused with the
    linear law and accepted with the cable law, which reads neither q nor H."""
    from towjax.systems.towfish_two_stage import build

    errors = dict(build.check(build.merged({"pigtail": {"law": "quadratic"}})))
    assert "pigtail.law" in errors and "quadratic" in errors["pigtail.law"]
    assert [p for p, _ in build.check(build.merged({"pigtail": {"length_m": 300.0}}))] == [
        "pigtail.normal_load_N_per_m"]  # fmt: skip
    assert build.check(build.merged({"pigtail": {"length_m": 300.0, "law": "cable"}})) == []
