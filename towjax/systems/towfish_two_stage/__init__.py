"""The two-stage towfish of seed 004 (a 220 kg towfish with two PID-controlled stern planes, on a
pigtail behind a depressor on the main catenary, 2005): ``model`` (``TowfishSystem``, the state
and the equations of motion), ``build`` (configuration, check, parameters, static equilibrium,
case), ``coefficients`` (the semi-empirical hull and fin coefficients), ``tuning``
(Ziegler-Nichols and the tuning objective), ``ensemble`` (the paper's findings judged over
fresh seas), ``entry`` (the registry entry).
"""

from towjax.core.registry import register_lazy as _register_lazy


def _entry():  # noqa: ANN202
    from towjax.systems.towfish_two_stage.entry import make_entry

    return make_entry()


_register_lazy("towfish_two_stage", _entry)
