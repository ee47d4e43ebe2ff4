"""A system defined only in the tests, through the public interface and the registry: a forced,
damped oscillator with a sampled proportional controller (zero-order hold).

    x'' + 2 zeta omega x' + omega^2 x = F cos(Omega t + phase) + u,   u = -K x(t_k) held on [t_k, t_k+1)

``phase`` is drawn from the case's PRNG key (uniform in [0, 2 pi)), so seeds change the run.
State: {"x" [m], "v" [m/s], "u" [m/s^2] (the held command, zero derivative)}. Registered as
``test_oscillator``; nothing in towjax/analysis, towjax/sweep or towjax/cli.py knows it.
"""

from __future__ import annotations

import math
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from towjax.analysis.metrics import half_range, masked_mean, window_mask
from towjax.core import Channel, Column, ConfigError, SimulationOptions, System, SystemEntry, TuneSpec, case_key
from towjax.core.registry import Case, Configuration, register

NAME = "test_oscillator"


class Oscillator(System):
    omega: jax.Array  # natural frequency [rad/s]
    zeta: jax.Array  # damping ratio [-]
    force: jax.Array  # forcing amplitude F [m/s^2]
    forcing_frequency: jax.Array  # Omega [rad/s]
    gain: jax.Array  # K [1/s^2] of the sampled controller
    key: jax.Array  # PRNG key data (uint32 (2,)) of the forcing phase
    period: float | None = eqx.field(static=True, default=None)  # sample period [s]

    channels = {
        "x": Channel("m", "x_m", 1.0, "m", "displacement"),
        "v": Channel("m/s", "v_mps", 1.0, "m/s", "velocity"),
        "u": Channel("m/s^2", "u_mps2", 1.0, "m/s^2", "held control command"),
    }
    metric_columns = {
        "x_amplitude_m": Column("m", "half the peak-to-peak range of x in the window"),
        "x_mean_square_m2": Column("m^2", "mean square of x in the window"),
    }
    derived_columns = {"phase_rad": Column("rad", "forcing phase drawn from the case's key")}

    def phase(self) -> jax.Array:
        return 2.0 * jnp.pi * jax.random.uniform(jax.random.wrap_key_data(self.key))

    def vector_field(self, t, y):
        a = (-(self.omega**2) * y["x"] - 2.0 * self.zeta * self.omega * y["v"]
             + self.force * jnp.cos(self.forcing_frequency * t + self.phase()) + y["u"])  # fmt: skip
        return {"x": y["v"], "v": a, "u": jnp.zeros_like(y["u"])}

    def outputs(self, t, y):
        return {"x": y["x"], "v": y["v"], "u": y["u"]}

    def diverged(self, channels):
        return jnp.max(jnp.abs(channels["x"]), axis=0) > 1e6

    @property
    def sample_period(self):
        return self.period

    def discrete_update(self, t, y):
        return {"x": y["x"], "v": y["v"], "u": -self.gain * y["x"]}

    def metrics(self, ts, channels, window_start):
        m = window_mask(ts, window_start)
        return {"x_amplitude": half_range(channels["x"], m), "x_mean_square": masked_mean(channels["x"] ** 2, m)}

    def metric_table(self, raw):
        return {"x_amplitude_m": np.asarray(raw["x_amplitude"]), "x_mean_square_m2": np.asarray(raw["x_mean_square"])}

    def derived_inputs(self, y0):
        phases = jax.vmap(lambda k: 2.0 * jnp.pi * jax.random.uniform(jax.random.wrap_key_data(k)))(self.key)
        return {"phase_rad": np.asarray(phases)}

    def equilibrium(self):
        z = jnp.zeros(())
        return {"x": z, "v": z, "u": z}


DEFAULT_CONFIG: dict[str, Any] = {
    "oscillator": {"omega_rad_per_s": 1.0, "zeta": 0.1, "force_mps2": 0.5, "forcing_frequency_rad_per_s": 0.7},
    "controller": {"gain_per_s2": 0.0, "sample_period_s": 0.0},
    "initial": {"x_m": 1.0, "v_mps": 0.0},
    "simulation": {"t_end_s": 20.0, "save_dt_s": 0.5, "solver": "rk4", "adaptive": True, "dt0_s": 0.01,
                   "rtol": 1e-10, "atol": 1e-10, "max_steps": 100_000},
    "metrics": {"window_start_s": 0.0},
}  # fmt: skip


def check(config: dict[str, Any]) -> list[tuple[str, str]]:
    from towjax.analysis.config import check_simulation

    errors = []
    for section, table in config.items():
        if section == "system":
            continue
        if section == "simulation":  # the section every system shares
            errors += check_simulation(table)
            continue
        if section not in DEFAULT_CONFIG or not isinstance(table, dict):
            errors.append((section, f"unknown section; expected one of {sorted(DEFAULT_CONFIG)}"))
            continue
        for key, value in table.items():
            if key not in DEFAULT_CONFIG[section]:
                errors.append((f"{section}.{key}", "unknown key"))
            elif section != "simulation" and (isinstance(value, bool) or not isinstance(value, int | float)
                                              or not math.isfinite(value)):  # fmt: skip
                errors.append((f"{section}.{key}", f"must be a finite number, got {value!r}"))
    osc = config.get("oscillator", {})
    if isinstance(osc, dict) and isinstance(osc.get("omega_rad_per_s"), int | float) and osc["omega_rad_per_s"] < 0:
        errors.append(("oscillator.omega_rad_per_s", f"must be >= 0, got {osc['omega_rad_per_s']!r}"))
    return errors


def build_case(config: dict[str, Any], seed: int = 0) -> Case:
    errors = check(config)
    if errors:
        raise ConfigError(errors)
    o, c, i, s = config["oscillator"], config["controller"], config["initial"], config["simulation"]
    period = float(c["sample_period_s"]) or None
    f = np.asarray
    system = Oscillator(
        omega=f(float(o["omega_rad_per_s"])), zeta=f(float(o["zeta"])), force=f(float(o["force_mps2"])),
        forcing_frequency=f(float(o["forcing_frequency_rad_per_s"])), gain=f(float(c["gain_per_s2"])),
        key=case_key(seed), period=period,
    )  # fmt: skip
    y0 = {"x": f(float(i["x_m"])), "v": f(float(i["v_mps"])), "u": f(0.0)}
    options = SimulationOptions(
        t_end=float(s["t_end_s"]), save_dt=float(s["save_dt_s"]), solver=s["solver"], adaptive=bool(s["adaptive"]),
        dt0=float(s["dt0_s"]), rtol=float(s["rtol"]), atol=float(s["atol"]), max_steps=int(s["max_steps"]),
    )  # fmt: skip
    return Case(system, y0, options, float(config["metrics"]["window_start_s"]), config)


def objective_terms(system, traj, window_start, weights):
    m = window_mask(traj.ts, window_start)
    return {"x": masked_mean(traj.channels["x"] ** 2, m), "effort": 1e-3 * system.gain**2}


ENTRY = register(
    SystemEntry(
        name=NAME,
        description="forced damped oscillator with a sampled P controller (tests only)",
        system_type=Oscillator,
        configuration=Configuration(
            defaults=DEFAULT_CONFIG, check=check, build_case=build_case, static_paths=("controller.sample_period_s",)
        ),
        tune=TuneSpec(objective_terms=objective_terms, parameters={"gain": (0.0, 5.0)}),
    )
)


def forced_response(t: np.ndarray, omega, zeta, F, Omega, phase, x0, v0) -> np.ndarray:
    """Analytic x(t) of x'' + 2 zeta omega x' + omega^2 x = F cos(Omega t + phase), 0 < zeta < 1."""
    denom = (omega**2 - Omega**2) ** 2 + (2 * zeta * omega * Omega) ** 2
    A = F * (omega**2 - Omega**2) / denom  # particular solution A cos(.) + B sin(.)
    B = F * 2 * zeta * omega * Omega / denom
    xp0 = A * math.cos(phase) + B * math.sin(phase)
    vp0 = Omega * (-A * math.sin(phase) + B * math.cos(phase))
    wd = omega * math.sqrt(1 - zeta**2)
    c1 = x0 - xp0
    c2 = (v0 - vp0 + zeta * omega * c1) / wd
    hom = np.exp(-zeta * omega * t) * (c1 * np.cos(wd * t) + c2 * np.sin(wd * t))
    return hom + A * np.cos(Omega * t + phase) + B * np.sin(Omega * t + phase)
