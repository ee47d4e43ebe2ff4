"""A barge towed in regular head (or any) waves on a spring towline or a bridle: seeds 002 and 003
(Fitriadhy et al., CFD of a towed barge in head waves). 6-DOF Cummins equation from the capytaine
databases ``barge_1B`` / ``barge_2B`` (Froude-scaled to the model), MMG calm-water hull forces,
the tug a point at constant velocity.

Files: ``model`` (``TowedBargeWaves``: state, loads, vector field, channels, metrics), ``hydro``
(Froude scaling of a database and its radiation fit), ``linear`` (the frequency-domain RAO of the
same model with the towline and forward speed), ``entry`` (configuration, checks, the registry
entry). docs/towed_barge_waves.md has the assumptions and the model-vs-CFD trends.
"""

from towjax.core.registry import register_lazy as _register_lazy
from towjax.systems.towed_barge_waves.model import TowedBargeWaves as TowedBargeWaves


def _entry():  # noqa: ANN202
    from towjax.systems.towed_barge_waves.entry import make_entry

    return make_entry()


_register_lazy("towed_barge_waves", _entry)
