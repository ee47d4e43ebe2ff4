"""The towed barge's weighted towline (issue 25: a towline whose length can matter):
``tow.towline = "catenary"`` hangs the single main line as an elastic catenary of submerged weight
``tow.towline_weight_N_per_m`` (``physics.towline_spring.catenary_force``). Checked here: the
steady tow's balance against MoorPy's catenary (an independent code), the weightless limit
against the seeds' spring in a simulation, the default left as it was, and every bad
combination refused naming its field. What the line does to seed 002's length trends is the
page's table (``sweeps/seed002_catenary.toml``) and the strict xfails' reasons in
``test_towed_barge.py``."""

from __future__ import annotations

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from towjax.analysis.simulate import simulate
from towjax.core import registry
from towjax.physics.hydrostatics import restoring_force
from towjax.systems.towed_barge_waves.model import rotation

NAME = "towed_barge_waves"
CHAIN = 0.19  # N/m: a 50 mm stud chain (467 N/m in water) at 1:50, / 50^2 (sweeps/seed002_catenary.toml)


def catenary_config(weight: float = CHAIN, **tow: float) -> dict:
    return {"bridle": {"legs": 0}, "tow": {"towline": "catenary", "towline_weight_N_per_m": weight, **tow}}


def test_steady_tow_balances_moorpys_catenary():
    """The calm-water equilibrium (``equilibrium``: Newton on the model's static loads) with the
    chain-weight line from a bow point 0.05 m above the waterline: the line's load on the bow,
    recomputed by MoorPy at the equilibrium's end points, balances the hydrostatics in heave and
    pitch to 1e-6 of the line's vertical pull (two solvers of the same catenary, both converged;
    the balance is the model's Newton to machine precision). The weight on the bow trims it down
    (pitch < 0, bow up positive) and sinks the hull (heave > 0, down)."""
    moorpy = pytest.importorskip("moorpy")
    system = registry.get(NAME).configuration.parameters(catenary_config(tow_point_height_m=0.05))
    eq = system.equilibrium()
    eta = np.asarray(eq["eta"])
    rot = np.asarray(rotation(*eta[3:]))
    arm = rot @ np.asarray(system.tow_point)
    bow = np.asarray(system.reference_position(jnp.asarray(0.0), eq["eta"])) + arm
    tug = np.asarray(system.tug_position(jnp.asarray(0.0)))
    span, depth = float(np.hypot(*(tug - bow)[:2])), float(bow[2] - tug[2])  # MoorPy's A (bow) is `depth` below B
    k, l0 = float(system.main.stiffness), float(system.main.length)
    fah, fav, _, _, _ = moorpy.catenary(span, depth, l0, k * l0, CHAIN, CB=-1000.0, Tol=1e-12, MaxIter=200)
    e = (tug - bow)[:2] / span
    line = np.array([fah * e[0], fah * e[1], -fav])  # NED: MoorPy's fAV < 0 pulls the bow down
    moment = np.cross(arm, line)
    hydro = np.asarray(restoring_force(system.db.hydrostatic_stiffness, eq["eta"]))
    assert abs(hydro[2] + line[2]) < 1e-6 * abs(fav), (hydro[2], line[2])
    assert abs(hydro[4] + moment[1]) < 1e-6 * abs(fav) * float(np.linalg.norm(arm)), (hydro[4], moment[1])
    assert eta[4] < 0.0 and eta[2] > 0.0, eta


def test_default_is_the_seeds_spring_and_the_model_is_static():
    """Unset, the line is the seeds' massless spring (no weight leaf: the default's parameters are
    what they were); ``tow.towline`` is a static path (it changes the line's code)."""
    cfg = registry.get(NAME).configuration
    assert cfg.defaults["tow"]["towline"] == "spring" and cfg.defaults["tow"]["towline_weight_N_per_m"] == 0.0
    assert "tow.towline" in cfg.static_paths
    assert cfg.parameters({}).line_weight is None
    assert float(cfg.parameters(catenary_config(0.02)).line_weight) == 0.02


def test_bridle_apex_balances_the_weighted_main_line():
    """Seed 002's symmetrical bridle with the chain-weight main line, at the calm-water
    equilibrium: the apex Newton (``bridle.solve_apex`` with the catenary's pull and its
    forward-mode Jacobian) balances the legs against the main line but for the solve's own
    regularisation k_reg (guess - apex) (k_reg = 1e-7 of the lines' stiffness; observed: the
    residual 5.5e-5 N is that term to 1 %, where the level spring's apex stays at the guess and
    leaves 7e-8 N), and the main line pulls the apex, so the bow, down (its weight)."""
    from towjax.physics.bridle import REGULARISATION, bridle_loads, rigid_apex

    system = registry.get(NAME).configuration.parameters({"tow": {"towline": "catenary",
                                                                  "towline_weight_N_per_m": CHAIN}})  # fmt: skip
    eq = system.equilibrium()
    eta = eq["eta"]
    rot = rotation(*eta[3:])
    r = system.reference_position(jnp.asarray(0.0), eta)
    arms = system.bridle.bow_points @ rot.T
    guess = r + rot @ rigid_apex(system.bridle)
    loads = bridle_loads(system.bridle, system.main, system.tug_position(jnp.asarray(0.0)), r + arms, guess,
                         system.line_weight)  # fmt: skip
    k_reg = REGULARISATION * float(system.main.stiffness + jnp.sum(system.bridle.leg_stiffness))
    regularisation = k_reg * float(jnp.linalg.norm(guess - loads.apex))
    assert float(loads.residual) == pytest.approx(regularisation, rel=0.01, abs=1e-9 * float(loads.main_tension))
    assert float(jnp.sum(loads.leg_forces[:, 2])) > 0.0  # the legs pull the bow down (NED z down)


@pytest.mark.slow
def test_weightless_catenary_runs_as_the_spring():
    """Seed 002's default case on a single line and on its bridle, 40 s: the catenary of 1e-6 N/m (its weight 1e-6 N
    against a 0.56 N pull) gives the spring's metrics to 1e-4 relative (the sag's effect is ~1e-6:
    the tolerance leaves room for the two codes' round-off over 4,000 steps)."""
    cfg = registry.get(NAME).configuration
    out = []
    for legs, tow in itertools.product((0, 2), ({}, {"towline": "catenary", "towline_weight_N_per_m": 1e-6})):
        base = {"bridle": {"legs": legs}, "simulation": {"t_end_s": 40.0}, "metrics": {"window_start_s": 20.0}}
        case = cfg.build_case({**base, "tow": tow})
        opts = case.options.kwargs()
        traj = jax.jit(lambda s, y, o=opts: simulate(s, y, **o))(case.system, case.initial_state)
        assert int(traj.status) == 0
        out.append({k: float(v) for k, v in case.system.metrics(traj.ts, traj.channels, case.window_start).items()})
    for spring, catenary in (out[:2], out[2:]):  # the single line, then the bridle
        for key in ("heave_amplitude", "pitch_amplitude", "surge_amplitude", "tension_max", "tension_mean"):
            assert catenary[key] == pytest.approx(spring[key], rel=1e-4), key


@pytest.mark.parametrize(
    ("config", "field", "words"),
    [
        (catenary_config(0.0), "tow.towline_weight_N_per_m", "must be > 0"),
        ({"bridle": {"legs": 0}, "tow": {"towline_weight_N_per_m": 0.1}}, "tow.towline_weight_N_per_m", "no weight"),
        (catenary_config(0.1, towline_stiffness_N_per_m=0.0), "tow.towline_stiffness_N_per_m", "EA"),
        ({"tow": {"towline": "chain"}}, "tow.towline", "chain"),
        (catenary_config(-0.1), "tow.towline_weight_N_per_m", "-0.1"),
    ],
)
def test_bad_towline_is_refused_naming_the_field(config, field, words):
    """Before anything is built: the catenary without a weight or a stiffness, a weight on the
    weightless spring, an unknown model and a negative weight."""
    errors = registry.get(NAME).configuration.check(config)
    assert any(path == field and words in msg for path, msg in errors), errors
