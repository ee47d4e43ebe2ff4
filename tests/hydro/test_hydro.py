"""Hydrodynamic databases, radiation state-space fit, wave excitation and a floating box in the
time domain (issue 11, second part). Reference numbers are copied here with their sources."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from floating_box_system import DOFS, FloatingBox

from towjax.analysis.simulate import simulate
from towjax.hydro import database
from towjax.physics import radiation
from towjax.physics.hydrostatics import box_stiffness
from towjax.physics.wave_excitation import excitation_transfer, wave_excitation_force
from towjax.physics.wave_kinematics import WaveComponents, dispersion_wavenumber

# Hulme (1982), J. Fluid Mech. 121, 443-463, Table 1 (heaving hemisphere, radius a, deep water):
# ka = w^2 a / g, added mass A / (rho 2/3 pi a^3), damping B / (rho 2/3 pi a^3 w); copied from the
# table as transcribed in LHEEA/Hulme_Heaving_Sphere, comparison/HulmeResult.dat
HULME = {0.5: (0.5861, 0.3391), 1.0: (0.4284, 0.2484), 2.0: (0.3884, 0.1031)}


@pytest.fixture(scope="module")
def db() -> database.HydroDatabase:
    return database.load("barge_1B")


@pytest.fixture(scope="module")
def fit(db) -> radiation.RadiationFit:
    return radiation.fit_radiation(np.asarray(db.frequency), np.asarray(db.added_mass), np.asarray(db.damping),
                                   np.asarray(db.added_mass_inf), DOFS, order=6, energetic=0.2)  # fmt: skip


@pytest.mark.slow  # one of the default run's slowest (issue 29's --durations pass); CI runs it
def test_capytaine_reproduces_hulme_hemisphere():
    """Heave added mass and damping of a floating hemisphere within 2 % of Hulme (1982) at ka = 0.5,
    1, 2. 1600 flat panels (40 x 80 on the sphere, lower half) and a waterplane lid: the flat-panel
    error is +1.2 to +1.4 % in added mass, <= 1 % in damping (it falls roughly as 1/panels: +2.1 to
    +2.8 % at 400 panels), so 2 % leaves a margin for the mesh without hiding a wrong convention."""
    cpt = pytest.importorskip("capytaine")
    mesh = cpt.mesh_sphere(radius=1.0, center=(0, 0, 0), resolution=(40, 80)).immersed_part()
    body = cpt.FloatingBody(mesh=mesh, lid_mesh=mesh.generate_lid(z=-0.01), dofs=cpt.rigid_body_dofs())
    solver = cpt.BEMSolver()
    rho, volume = 1000.0, 2.0 / 3.0 * np.pi
    for ka, (mu, lam) in HULME.items():
        r = solver.solve(cpt.RadiationProblem(body=body, radiating_dof="Heave", wavenumber=ka, water_depth=np.inf,
                                              rho=rho), keep_details=False)  # fmt: skip
        added, damping = (
            r.added_masses["Heave"] / (rho * volume),
            r.radiation_dampings["Heave"] / (rho * volume * r.omega),
        )
        assert added == pytest.approx(mu, rel=0.02), ka
        assert damping == pytest.approx(lam, rel=0.02), ka


def test_database_records_its_provenance_and_hydrostatics(db):
    """The table carries its mesh, density, depth and capytaine version; the mesh's hydrostatics
    agree with the box's closed form (C_33 exactly: the waterplane is a panelled rectangle; C_55 to
    0.5 %: capytaine integrates the first moments over flat panels)."""
    meta = database.metadata("barge_1B")
    for key in ("mesh", "water_density_kg_m3", "depth_m", "capytaine_version", "hull"):
        assert key in meta
    assert meta["length_m"] == 60.96 and meta["breadth_m"] == 10.67 and meta["draft_m"] == 2.74  # seed 002 Table 1
    closed = np.asarray(box_stiffness(60.96, 10.67, 2.74, 1025.0, 9.80665))
    c = np.asarray(db.hydrostatic_stiffness)
    assert c[2, 2] == pytest.approx(closed[2, 2], rel=1e-9)
    assert c[4, 4] == pytest.approx(closed[4, 4], rel=5e-3)
    assert float(db.displaced_volume) == pytest.approx(60.96 * 10.67 * 2.74, rel=1e-9)
    # low-frequency limit of the heave excitation: the Froude-Krylov force -rho g A_wp (upward
    # under a crest, z down), 1.5 % at w = 0.1 rad/s (kL = 0.06; the pressure decays with depth)
    f = np.asarray(db.excitation)[0, -1, 2]
    assert f.real == pytest.approx(-closed[2, 2], rel=0.015) and abs(f.imag) < 1e-2 * abs(f.real)
    # and of the pitch moment in head seas (waves travelling to -x): eta = a cos(w t + k x) along the
    # hull gives rho g B a int x cos(w t + k x) dx = -rho g B a k L^3 / 12 sin(w t) for kL << 1, i.e.
    # F_5 = +i rho g B k L^3 / 12 (bow up, x forward, z down, exp(+i w t)); 1 % at kL = 0.06
    k = 0.1**2 / 9.80665
    m5 = np.asarray(db.excitation)[0, -1, 4]
    assert m5.imag == pytest.approx(1025.0 * 9.80665 * 10.67 * k * 60.96**3 / 12, rel=0.01)
    assert abs(m5.real) < 1e-2 * abs(m5.imag)


@pytest.mark.parametrize(
    ("hull", "length", "breadth", "draft", "shape"),
    [("barge_1B", 60.96, 10.67, 2.74, "box"), ("barge_2B", 61.05, 21.34, 2.74, "box"),
     ("barge_1B_raked", 60.96, 10.67, 2.74, 1646.2), ("barge_2B_raked", 61.05, 21.34, 2.74, 3292.4),
     ("barge_yoon_kim", 48.0, 15.0, 1.0, "box"), ("tug_yoon_kim", 20.0, 4.30, 1.02, "wigley")],
)  # fmt: skip
def test_every_database_loads_with_its_hydrostatics_and_heave_pitch_kramers_kronig(hull, length, breadth, draft, shape):
    """Dimensions as transcribed (seed 002 Table 1; seed 003's 2B, 2.5 m panels; seed 001 Table 1), the heave
    stiffness of the waterplane (box and raked barge L B: the rakes reach the waterline at the ends; Wigley
    2/3 L B) within 0.5 % (panelled waterline), the displaced volume (box L B d and the raked barges the seeds'
    volumes (shape given as the number), both exact to round-off: flat panels on a hull of planes; Wigley
    4/9 L B d within 2 %: flat panels on curved sections, observed -1.1 %), and heave and pitch Kramers-Kronig
    within 4 % of A's range below 0.9 w_max (observed <= 2.9 %)."""
    db = database.load(hull)
    assert dict(db.dimensions) == {"length_m": length, "breadth_m": breadth, "draft_m": draft}
    rho_g = float(db.water_density * db.gravity)
    if shape == "wigley":
        area, volume = 2 / 3 * length * breadth, 4 / 9 * length * breadth * draft
    else:
        area, volume = length * breadth, length * breadth * draft if shape == "box" else shape
    assert float(db.hydrostatic_stiffness[2, 2]) == pytest.approx(rho_g * area, rel=5e-3)
    assert float(db.displaced_volume) == pytest.approx(volume, rel=1e-9 if shape != "wigley" else 2e-2)
    w = np.asarray(db.frequency)
    a, a_inf = np.asarray(db.added_mass), np.asarray(db.added_mass_inf)
    a_kk = radiation.kramers_kronig_added_mass(w, np.asarray(db.damping), a_inf)
    for dof in (2, 4):
        span = np.ptp(np.concatenate([a[:, dof, dof], [a_inf[dof, dof]]]))
        err = np.max(np.abs(a_kk[:, dof, dof] - a[:, dof, dof])[w <= 0.9 * w[-1]]) / span
        assert err < 0.04, (hull, database.DOFS[dof], err)


def test_kramers_kronig_consistency(db):
    """A(w) - A(inf) from B(w) by the Kramers-Kronig integral matches the BEM added mass within 4 % of
    the range of A (over the band and A(inf)) at w <= 0.9 w_max (observed: surge 1.0, sway 0.8,
    heave 2.0, pitch 2.9, yaw 1.6 %); at the band's edge the damping's extrapolated tail weighs in
    (up to 7 % there). Roll is left out: its potential damping is four orders below the others,
    so its added mass barely varies and the ratio measures the mesh's noise (6 %)."""
    w = np.asarray(db.frequency)
    a, b, a_inf = np.asarray(db.added_mass), np.asarray(db.damping), np.asarray(db.added_mass_inf)
    a_kk = radiation.kramers_kronig_added_mass(w, b, a_inf)
    inside = w <= 0.9 * w[-1]
    for dof in (0, 1, 2, 4, 5):
        span = np.ptp(np.concatenate([a[:, dof, dof], [a_inf[dof, dof]]]))
        err = np.max(np.abs(a_kk[:, dof, dof] - a[:, dof, dof])[inside]) / span
        assert err < 0.04, (database.DOFS[dof], err)


def test_state_space_fit_reproduces_damping_added_mass_and_impulse_response(fit):
    """Order-6 ERA fits of heave and pitch: B and A within 5 % pointwise over the energetic band
    (B >= 20 % of its peak; observed: B 0.7 and 1.1 %, A 1.1 and 1.1 % with the re-estimated A_inf,
    which moves by -0.6 and -0.7 % of max A) and K(t) within 2 % of its peak (observed 0.4 and
    0.5 %); all poles stable."""
    for pair in [(2, 2), (4, 4)]:
        e = fit.errors[pair]
        assert e["damping_pointwise"] < 0.05 and e["added_mass_pointwise"] < 0.05, (pair, e)
        assert e["impulse"] < 0.02, (pair, e)
    assert (2, 4) not in fit.errors  # heave-pitch coupling of the fore-aft symmetric box is zero
    assert np.all(np.linalg.eigvals(np.asarray(fit.model.a)).real < 0)
    t = np.linspace(0.0, 30.0, 61)
    ss = fit.model
    k_ss = np.stack([np.asarray(ss.c) @ jax.scipy.linalg.expm(ss.a * s) @ np.asarray(ss.b) for s in t])
    db = database.load("barge_1B")
    k_ref = radiation.impulse_response(np.asarray(db.frequency), np.asarray(db.damping)[:, [2, 4]][:, :, [2, 4]], t)
    assert np.max(np.abs(k_ss[:, 0, 0] - k_ref[:, 0, 0])) < 0.02 * np.max(np.abs(k_ref[:, 0, 0]))
    assert np.max(np.abs(k_ss[:, 1, 1] - k_ref[:, 1, 1])) < 0.02 * np.max(np.abs(k_ref[:, 1, 1]))


@pytest.mark.parametrize("hull", database.HULLS)
def test_state_space_fit_of_every_shipped_hull_within_5_percent(hull):
    """Order-6 ERA fits of heave and pitch of every shipped database: B and A within 5 % pointwise
    over the energetic band (B >= 20 % of its peak) and K(t) within 5 % of its peak; all poles
    stable. Observed: barge_1B B 0.7, 1.1 %, A 1.1, 1.1 %, K 0.4, 0.5 %; barge_yoon_kim B 1.3, 1.1 %,
    A 0.2, 0.2 %, K 0.6, 0.7 %; tug_yoon_kim (order 5 in heave, where order 6 gives an unstable pole)
    B 1.9, 3.2 %, A 3.2, 1.8 %, K 1.8, 3.9 % -- its band reaches the table's last frequency, 4 rad/s,
    so K(t) leans on the extrapolated damping tail; barge_2B B 1.2, 1.7 %, A 0.7, 0.6 %, K 0.3, 0.4 %;
    barge_1B_raked B 4.3, 2.1 %, A 4.6, 3.8 %, K 1.0, 1.0 % (the closest to the bound);
    barge_2B_raked B 1.0, 1.9 %, A 1.6, 1.0 %, K 0.7, 1.3 %. On the tug's first, coarser mesh (0.7 m panels)
    the added mass at the band's top was 14 % off: the table itself, not the fit (0.7 m and 0.35 m
    panels differ there by 15 %, 0.35 m and 0.25 m by 0.7 %)."""
    db = database.load(hull)
    fit = radiation.fit_radiation(np.asarray(db.frequency), np.asarray(db.added_mass), np.asarray(db.damping),
                                  np.asarray(db.added_mass_inf), DOFS, order=6, energetic=0.2)  # fmt: skip
    for pair in [(2, 2), (4, 4)]:
        e = fit.errors[pair]
        assert e["damping_pointwise"] < 0.05 and e["added_mass_pointwise"] < 0.05, (hull, pair, e)
        assert e["impulse"] < 0.05, (hull, pair, e)
    assert np.all(np.linalg.eigvals(np.asarray(fit.model.a)).real < 0)


def regular_wave(omega: float, amplitude: float, direction: float) -> WaveComponents:
    f = jnp.asarray
    return WaveComponents(amplitude=f([amplitude]), frequency=f([omega]), wavenumber=dispersion_wavenumber(f([omega])),
                          phase=f([0.0]), direction=f([direction]), depth=f(jnp.inf), gravity=f(9.80665))  # fmt: skip


def rao(db: database.HydroDatabase, mass: np.ndarray, omega: float, beta: float) -> np.ndarray:
    """Frequency-domain heave and pitch per unit amplitude: [-w^2 (M + A(w)) + i w B(w) + C] xi = F(w, beta)."""
    d = list(DOFS)
    i = int(np.argmin(np.abs(np.asarray(db.frequency) - omega)))
    assert abs(float(db.frequency[i]) - omega) < 1e-9  # a tabulated frequency: no interpolation
    a, b = np.asarray(db.added_mass)[i][np.ix_(d, d)], np.asarray(db.damping)[i][np.ix_(d, d)]
    c = np.asarray(db.hydrostatic_stiffness)[np.ix_(d, d)]
    f = np.asarray(excitation_transfer(db, omega, beta))[d]
    return np.linalg.solve(-(omega**2) * (mass + a) + 1j * omega * b + c, f)


def test_floating_box_settles_to_the_frequency_domain_rao(db, fit):
    """Heave and pitch of the free box in regular head waves (ship heading north, waves travelling
    south), integrated 240 s (RK4, 0.05 s) from rest, then the amplitude and phase at the wave
    frequency over the last 80 s, against the RAO of the same database: the complex amplitude within
    2 % at 0.8 and 1.1 rad/s (below and near the heave and pitch resonances; observed heave 0.17 and
    0.30 %, pitch 0.16 and 0.31 %: what is left is the fit's added mass and damping error). Mass rho V and
    pitch radius of gyration 0.25 L (an assumption: the seeds give none)."""
    rho_v = float(db.water_density * db.displaced_volume)
    mass = np.diag([rho_v, rho_v * (0.25 * 60.96) ** 2])
    amplitude = 0.5
    for omega in (0.8, 1.1):
        system = FloatingBox(
            db=db, radiation=fit.model, waves=regular_wave(omega, amplitude, np.pi), mass=jnp.asarray(mass)
        )
        traj = simulate(
            system, system.initial_state(), t_end=240.0, save_dt=0.25, solver="rk4", adaptive=False, dt0=0.05
        )
        ts = np.asarray(traj.ts)
        keep = ts >= 160.0
        basis = np.stack([np.cos(omega * ts[keep]), -np.sin(omega * ts[keep])], axis=1)  # Re(z e^{iwt})
        expected = rao(db, mass, omega, np.pi) * amplitude
        for k, name in enumerate(("heave", "pitch")):
            coef, *_ = np.linalg.lstsq(basis, np.asarray(traj.channels[name])[keep], rcond=None)
            z = coef[0] + 1j * coef[1]
            assert abs(z - expected[k]) < 0.02 * abs(expected[k]), (omega, name, z, expected[k])


def test_excitation_interpolates_mirrors_and_moves_with_the_body(db):
    """At a tabulated (w, beta) the transfer function is the table's; beta < 0 mirrors sway, roll and
    yaw; a body moving at the wave's phase speed sees a constant phase (encounter frequency 0)."""
    table = np.asarray(db.excitation)
    np.testing.assert_allclose(
        np.asarray(excitation_transfer(db, db.frequency[10], db.heading[2])), table[10, 2], rtol=1e-12
    )
    mirrored = np.asarray(excitation_transfer(db, db.frequency[10], -db.heading[2]))
    np.testing.assert_allclose(mirrored, table[10, 2] * np.array([1, -1, 1, -1, 1, -1]), rtol=1e-12)
    w = 1.0
    waves = regular_wave(w, 1.0, 0.0)
    c = w / float(waves.wavenumber[0])
    f = jax.vmap(lambda t: wave_excitation_force(db, waves, t, x=c * t, velocity_north=0.0))(jnp.array([0.0, 3.0, 7.0]))
    np.testing.assert_allclose(np.asarray(f), np.repeat(np.asarray(f[:1]), 3, axis=0), rtol=1e-9, atol=1e-6)


def test_wave_load_field_is_batched_and_differentiable(db, fit):
    """vmap over sea states equals a loop; d(heave acceleration)/d(amplitude) matches finite differences."""
    system = FloatingBox(
        db=db, radiation=fit.model, waves=regular_wave(0.9, 1.0, np.pi), mass=jnp.diag(jnp.array([1.8e6, 4.2e8]))
    )
    y = system.initial_state()

    @jax.jit
    def accel(amplitude, t):
        s = FloatingBox(db=db, radiation=fit.model, waves=regular_wave(0.9, amplitude, np.pi), mass=system.mass)
        return s.vector_field(t, y)["nu"][0]

    ts = jnp.array([0.3, 1.7, 4.1])
    batched = jax.vmap(accel, in_axes=(None, 0))(1.0, ts)
    np.testing.assert_allclose(np.asarray(batched), [float(accel(1.0, t)) for t in ts], rtol=1e-12)
    g = jax.grad(accel)(1.0, 0.3)
    fd = (accel(1.0 + 1e-4, 0.3) - accel(1.0 - 1e-4, 0.3)) / 2e-4
    assert float(g) == pytest.approx(float(fd), rel=1e-7)


def test_bad_input_names_the_field(db):
    """A database for another hull, a frequency outside the table, an unknown hull: errors naming the field."""
    with pytest.raises(ValueError, match=r"hull\.length_m: .*barge_1B.*60\.96.*80"):
        database.check_hull(db, length_m=80.0, breadth_m=10.67)
    with pytest.raises(ValueError, match=r"hull\.beam_m: not a hull dimension"):
        database.check_hull(db, beam_m=10.67)
    database.check_hull(db, length_m=60.96, breadth_m=10.67, draft_m=2.74)
    with pytest.raises(ValueError, match=r"waves\.frequency: 3 rad/s lies outside .*\[0\.1, 2\.2\]"):
        database.check_frequencies(db, [0.5, 3.0], field="waves.frequency")
    database.check_frequencies(db, [0.1, 1.0, 2.2])
    waves = regular_wave(2.0, 1.0, 0.0)
    database.check_waves(db, waves)
    with pytest.raises(ValueError, match=r"waves\.encounter_frequency: 2\.8\d* rad/s at 2 m/s lies outside"):
        database.check_waves(db, waves, speed_max=2.0)
    with pytest.raises(ValueError, match=r"sea\.frequency: 3 rad/s"):
        database.check_waves(db, regular_wave(3.0, 1.0, 0.0), field="sea")
    with pytest.raises(ValueError, match=r"hull: no hydrodynamic database for 'tug_SL_1_0'"):
        database.load("tug_SL_1_0")


@pytest.mark.parametrize(("hull", "rake"), [("barge_1B_raked", 4.652), ("barge_2B_raked", 4.742)])
def test_raked_barge_database_is_the_seeds_hull(hull, rake):
    """The raked barges (issue 25: the seeds' hull, not a box): rakes r = L (1 - V / (L B d)) of
    4.652 m (1B: L 60.96, B 10.67, d 2.74, V 1646.2 m^3, seed 002 Table 1) and 4.742 m (2B: 61.05,
    21.34, 2.74, 3292.4 m^3) to 1 mm (hand arithmetic); the stored mesh's wetted surface equals
    the planes' sum ``raked_wetted_surface`` to 1e-9 (exact geometry) and is smaller than the box's;
    the centre of buoyancy amidships leaves heave and pitch uncoupled in the hydrostatics
    (|C35| < 1e-6 C55 L); the mass the rakes remove (8 %) shows in the excitation: heave and pitch
    excitation at lambda = L in head seas differ from the box's (the shape is not a relabelled box)."""
    from towjax.hydro.make_db import HULLS, rake_length
    from towjax.physics.ship_resistance import box_wetted_surface, raked_wetted_surface

    spec = HULLS[hull]
    dims = (spec["length_m"], spec["breadth_m"], spec["draft_m"])
    r = rake_length(*dims, spec["volume_m3"])
    assert r == pytest.approx(rake, abs=1e-3)
    meta = database.metadata(hull)
    assert meta["wetted_surface_m2"] == pytest.approx(raked_wetted_surface(*dims, r), rel=1e-9)
    assert meta["wetted_surface_m2"] < box_wetted_surface(*dims)
    db, box = database.load(hull), database.load(hull.removesuffix("_raked"))
    c = np.asarray(db.hydrostatic_stiffness)
    assert abs(c[2, 4]) < 1e-6 * c[4, 4] / spec["length_m"]
    omega = float(np.sqrt(9.80665 * 2 * np.pi / spec["length_m"]))
    f, f_box = (np.abs(np.asarray(excitation_transfer(d, omega, np.pi))) for d in (db, box))
    assert abs(f[2] / f_box[2] - 1) > 0.03 and abs(f[4] / f_box[4] - 1) > 0.02


def test_rake_length_refuses_a_volume_no_rake_gives():
    """A volume the box cannot hold, or one that needs rakes longer than half the hull: ValueError
    naming the field and the value."""
    from towjax.hydro.make_db import rake_length

    with pytest.raises(ValueError, match=r"volume_m3: 2000\.0 needs a rake of -?\d.* outside \(0, L/2\)"):
        rake_length(60.96, 10.67, 2.74, 2000.0)
    with pytest.raises(ValueError, match=r"volume_m3: 500\.0"):
        rake_length(60.96, 10.67, 2.74, 500.0)
