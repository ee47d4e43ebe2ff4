"""Draw the wave-load figure of docs/environment.md into docs/hydro/ (run from the repository root):

    python docs/make_hydro_figures.py

- rao.png: heave and pitch RAOs in head seas of the hulls of towjax/presets/hydro
  (frequency domain: [-w^2 (M + A(w)) + i w B(w) + C] xi = F(w, pi), mass rho V, pitch radius of
  gyration 0.25 L), and for the barge 1B the amplitudes that a time-domain run settles to
  (Cummins' equation with the fitted state-space radiation, RK4 at 0.05 s for 240 s, amplitude
  over the last 80 s), the check of tests/hydro/test_hydro.py drawn at more frequencies.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import towjax

towjax.enable_x64()

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from towjax.hydro import database  # noqa: E402
from towjax.physics import radiation  # noqa: E402
from towjax.physics.wave_excitation import wave_excitation_force  # noqa: E402
from towjax.physics.wave_kinematics import WaveComponents, dispersion_wavenumber  # noqa: E402

OUT = Path(__file__).resolve().parent / "hydro"
D = [2, 4]


def mass_matrix(db: database.HydroDatabase) -> np.ndarray:
    m = float(db.water_density * db.displaced_volume)
    return np.diag([m, m * (0.25 * dict(db.dimensions)["length_m"]) ** 2])


def rao(db: database.HydroDatabase) -> tuple[np.ndarray, np.ndarray]:
    w = np.asarray(db.frequency)
    m, c = mass_matrix(db), np.asarray(db.hydrostatic_stiffness)[np.ix_(D, D)]
    out = []
    for i, wi in enumerate(w):
        a, b = np.asarray(db.added_mass)[i][np.ix_(D, D)], np.asarray(db.damping)[i][np.ix_(D, D)]
        out.append(np.linalg.solve(-(wi**2) * (m + a) + 1j * wi * b + c, np.asarray(db.excitation)[i, -1, D]))
    return w, np.abs(np.asarray(out))


def time_domain(db: database.HydroDatabase, omegas: np.ndarray) -> np.ndarray:
    fit = radiation.fit_radiation(np.asarray(db.frequency), np.asarray(db.added_mass), np.asarray(db.damping),
                                  np.asarray(db.added_mass_inf), tuple(D), order=6, energetic=0.2)  # fmt: skip
    ss, d = fit.model, jnp.asarray(D)
    inertia = jnp.asarray(mass_matrix(db)) + ss.added_mass_inf
    stiffness = db.hydrostatic_stiffness[d][:, d]
    dt, steps = 0.05, 4800

    def run(w):
        f = jnp.asarray
        waves = WaveComponents(amplitude=f([1.0]), frequency=w[None], wavenumber=dispersion_wavenumber(w[None]),
                               phase=f([0.0]), direction=f([np.pi]), depth=f(jnp.inf), gravity=f(9.80665))  # fmt: skip

        def field(t, y):
            eta, nu, x = y
            force = wave_excitation_force(db, waves, t)[d] - stiffness @ eta - radiation.memory_force(ss, x)
            return nu, jnp.linalg.solve(inertia, force), radiation.memory_derivative(ss, x, nu)

        def step(y, i):
            t = i * dt
            k1 = field(t, y)
            k2 = field(t + dt / 2, jax.tree.map(lambda a, b: a + dt / 2 * b, y, k1))
            k3 = field(t + dt / 2, jax.tree.map(lambda a, b: a + dt / 2 * b, y, k2))
            k4 = field(t + dt, jax.tree.map(lambda a, b: a + dt * b, y, k3))
            y = jax.tree.map(lambda a, b1, b2, b3, b4: a + dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4), y, k1, k2, k3, k4)
            return y, y[0]

        y0 = (jnp.zeros(2), jnp.zeros(2), jnp.zeros(ss.order))
        _, eta = jax.lax.scan(step, y0, jnp.arange(steps))
        return 0.5 * (jnp.max(eta[-1600:], axis=0) - jnp.min(eta[-1600:], axis=0))

    return np.asarray(jax.jit(jax.vmap(run))(jnp.asarray(omegas)))


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    for name in database.HULLS:
        db = database.load(name)
        w, r = rao(db)
        for k, ax in enumerate(axes):
            ax.plot(w, r[:, k] * (1.0 if k == 0 else 180.0 / np.pi), label=name)
    db = database.load("barge_1B")
    omegas = np.linspace(0.3, 2.0, 18)
    td = time_domain(db, omegas)
    for k, ax in enumerate(axes):
        ax.plot(omegas, td[:, k] * (1.0 if k == 0 else 180.0 / np.pi), "ko", ms=4, mfc="none",
                label="barge_1B, time domain")  # fmt: skip
        ax.set_xlabel("wave frequency [rad/s]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("heave amplitude / wave amplitude [-]")
    axes[1].set_ylabel("pitch amplitude / wave amplitude [deg/m]")
    axes[0].set_title("heave, head seas")
    axes[1].set_title("pitch, head seas")
    axes[1].legend(fontsize=8)
    fig.savefig(OUT / "rao.png", dpi=120)
    print(OUT / "rao.png")


if __name__ == "__main__":
    main()
