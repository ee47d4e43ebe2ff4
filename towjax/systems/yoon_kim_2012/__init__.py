"""The towing system of seed 001, Yoon & Kim (2012): a 6-DOF tug (MMG manoeuvring forces with
Kijima's derivatives, heave/roll/pitch from the ``tug_yoon_kim`` database), an elastic
multi-element towline (``towjax.physics.towline_elastic``) and a 3-DOF barge, in the standard
manoeuvres of Table 3 (straight running, course change, zig-zag, turning circle), in calm water,
beam seas and a side current.

Files: ``model`` (``YoonKimTow``, the state and the equations of motion), ``tables`` (channels,
metric and derived columns), ``metrics`` (the ITTC/IMO manoeuvre metrics), ``entry`` (the
scenario schema, the case builder and the registry entry), ``plots``. Data:
``towjax/systems/yoon_kim_2012/yoon_kim_2012.toml``.
"""

from towjax.core.registry import register_lazy as _register_lazy


def _entry():  # noqa: ANN202
    from towjax.systems.yoon_kim_2012.entry import make_entry

    return make_entry()


_register_lazy("yoon_kim_2012", _entry)
