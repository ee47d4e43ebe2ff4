"""A system defined only in the tests whose initial state depends on its tuned leaves: a damped
oscillator under a steady load and a wave-like forcing, held by a sampled PI controller that
starts trimmed (its integrator already holding the load).

    x'' + 2 zeta omega x' + omega^2 x = F0 + F cos(Omega t) + u,
    at t_k = k T:  I <- I + T x(t_k),   u = -K (x(t_k) + I / Ti)   held on [t_k, t_k+1)

The case starts at the trim x = 0, v = 0, u = -F0, which the integrator holds with I = F0 Ti / K:
the initial state depends on the tuned leaves K and Ti, so a tuner that scored a trial gain from
the state built for the starting gain would start that trial with a kick, u = -F0 K' / K, that a
case built with K' does not have (``consistent_initial_state`` recomputes I). Its working range
is |x| <= ``x_limit`` (a run beyond it: status ``out_of_range``, metrics kept). State: {"x" [m],
"v" [m/s], "u" [m/s^2] (the held command), "integral" [m s]}. Registered as
``test_trimmed_oscillator``; nothing in towjax/analysis, towjax/sweep or towjax/cli.py knows it.
"""

from __future__ import annotations

import math
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from towjax.analysis.metrics import masked_max, masked_mean, window_mask
from towjax.core import Channel, Column, ConfigError, SimulationOptions, System, SystemEntry, TuneSpec
from towjax.core.registry import Case, Configuration, register

NAME = "test_trimmed_oscillator"


class TrimmedOscillator(System):
    omega: jax.Array  # natural frequency [rad/s]
    zeta: jax.Array  # damping ratio [-]
    load: jax.Array  # steady load F0 [m/s^2]
    force: jax.Array  # forcing amplitude F [m/s^2]
    forcing_frequency: jax.Array  # Omega [rad/s]
    gain: jax.Array  # K [1/s^2]
    integral_time: jax.Array  # Ti [s]
    x_limit: jax.Array  # working range of x [m]: beyond it the run is flagged out_of_range
    period: float = eqx.field(static=True, default=0.1)  # sample period T [s]

    channels = {
        "x": Channel("m", "x_m", 1.0, "m", "displacement"),
        "u": Channel("m/s^2", "u_mps2", 1.0, "m/s^2", "held control command"),
    }
    metric_columns = {"x_max_abs_m": Column("m", "largest |x| in the window")}

    def vector_field(self, t, y):
        a = (-(self.omega**2) * y["x"] - 2.0 * self.zeta * self.omega * y["v"] + self.load
             + self.force * jnp.cos(self.forcing_frequency * t) + y["u"])  # fmt: skip
        z = jnp.zeros_like(y["u"])
        return {"x": y["v"], "v": a, "u": z, "integral": z}

    def outputs(self, t, y):
        return {"x": y["x"], "u": y["u"]}

    @property
    def sample_period(self):
        return self.period

    def discrete_update(self, t, y):
        integral = y["integral"] + self.period * y["x"]
        return {**y, "integral": integral, "u": -self.gain * (y["x"] + integral / self.integral_time)}

    def diverged(self, channels):
        return jnp.max(jnp.abs(channels["x"]), axis=0) > 1e6

    def out_of_range(self, channels):
        return jnp.max(jnp.abs(channels["x"]), axis=0) > self.x_limit

    def metrics(self, ts, channels, window_start):
        return {"x_max_abs": masked_max(jnp.abs(channels["x"]), window_mask(ts, window_start))}

    def metric_table(self, raw):
        return {"x_max_abs_m": np.asarray(raw["x_max_abs"])}

    def consistent_initial_state(self, y0):
        """The integrator holding the trim command u = -F0 for this K and Ti: I = F0 Ti / K."""
        return {**y0, "integral": self.load * self.integral_time / self.gain}


DEFAULT_CONFIG: dict[str, Any] = {
    "oscillator": {"omega_rad_per_s": 1.0, "zeta": 0.1, "load_mps2": 2.0, "force_mps2": 0.3,
                   "forcing_frequency_rad_per_s": 0.8},
    "controller": {"gain_per_s2": 1.0, "integral_time_s": 3.0},
    "range": {"x_limit_m": 5.0},
    "simulation": {"t_end_s": 20.0, "save_dt_s": 0.1, "solver": "rk4", "dt0_s": 0.02},
    "metrics": {"window_start_s": 0.0},
}  # fmt: skip


def check(config: dict[str, Any]) -> list[tuple[str, str]]:
    errors = []
    for section, table in config.items():
        if section == "system":
            continue
        if section not in DEFAULT_CONFIG or not isinstance(table, dict):
            errors.append((section, f"unknown section; expected one of {sorted(DEFAULT_CONFIG)}"))
            continue
        for key, value in table.items():
            if key not in DEFAULT_CONFIG[section]:
                errors.append((f"{section}.{key}", "unknown key"))
            elif key != "solver" and (isinstance(value, bool) or not isinstance(value, int | float)
                                      or not math.isfinite(value)):  # fmt: skip
                errors.append((f"{section}.{key}", f"must be a finite number, got {value!r}"))
    return errors


def build_case(config: dict[str, Any], seed: int = 0) -> Case:
    errors = check(config)
    if errors:
        raise ConfigError(errors)
    o, c, s = config["oscillator"], config["controller"], config["simulation"]
    x_limit = float(config.get("range", DEFAULT_CONFIG["range"])["x_limit_m"])
    f = np.asarray
    system = TrimmedOscillator(
        omega=f(float(o["omega_rad_per_s"])), zeta=f(float(o["zeta"])), load=f(float(o["load_mps2"])),
        force=f(float(o["force_mps2"])), forcing_frequency=f(float(o["forcing_frequency_rad_per_s"])),
        gain=f(float(c["gain_per_s2"])), integral_time=f(float(c["integral_time_s"])), x_limit=f(x_limit),
    )  # fmt: skip
    y0 = {"x": f(0.0), "v": f(0.0), "u": f(-float(o["load_mps2"]))}
    y0 = jax.tree.map(np.asarray, system.consistent_initial_state(y0))  # the builder's own rule
    options = SimulationOptions(t_end=float(s["t_end_s"]), save_dt=float(s["save_dt_s"]), solver=s["solver"],
                                adaptive=False, dt0=float(s["dt0_s"]))  # fmt: skip
    return Case(system, y0, options, float(config["metrics"]["window_start_s"]), config)


def objective_terms(system, traj, window_start, weights):
    m = window_mask(traj.ts, window_start)
    return {"x": masked_mean(traj.channels["x"] ** 2, m),
            "effort": 1e-2 * masked_mean((traj.channels["u"] + system.load) ** 2, m)}  # fmt: skip


ENTRY = register(
    SystemEntry(
        name=NAME,
        description="damped oscillator under a load, held by a sampled PI controller started trimmed (tests only)",
        system_type=TrimmedOscillator,
        configuration=Configuration(defaults=DEFAULT_CONFIG, check=check, build_case=build_case),
        tune=TuneSpec(objective_terms=objective_terms, parameters={"gain": (0.1, 5.0), "integral_time": (0.5, 20.0)}),
    )
)
