"""The tug-towline-barge system of Fitriadhy & Yasukawa (2011): an MMG tug with twin propellers,
twin rudders and an autopilot, a 2-D lumped-mass towline of rigid segments, an unpropelled barge.

Files: ``model`` (``TowingSystem``, the state, the O(N) and Lagrangian equations of motion),
``tables`` (channels, metric and derived columns), ``metrics`` (Table 5), and the registry
entry below. The model's functions are re-exported here, so
``from towjax.systems import tug_towline_barge as ttb; ttb.vector_field(t, y, system)`` works.
"""

from towjax.core.registry import register_lazy as _register_lazy  # noqa: E402
from towjax.systems.tug_towline_barge.model import (
    TowingSystem as TowingSystem,
)
from towjax.systems.tug_towline_barge.model import (
    TowState as TowState,
)
from towjax.systems.tug_towline_barge.model import (
    accelerations as accelerations,
)
from towjax.systems.tug_towline_barge.model import (
    accelerations_lagrange as accelerations_lagrange,
)
from towjax.systems.tug_towline_barge.model import (
    barge_hydrodynamic_forces as barge_hydrodynamic_forces,
)
from towjax.systems.tug_towline_barge.model import (
    canonical_for_straight_towing as canonical_for_straight_towing,
)
from towjax.systems.tug_towline_barge.model import (
    generalised_forces_w as generalised_forces_w,
)
from towjax.systems.tug_towline_barge.model import (
    inertias as inertias,
)
from towjax.systems.tug_towline_barge.model import (
    initial_state as initial_state,
)
from towjax.systems.tug_towline_barge.model import (
    kinetic_energy as kinetic_energy,
)
from towjax.systems.tug_towline_barge.model import (
    n_coordinates as n_coordinates,
)
from towjax.systems.tug_towline_barge.model import (
    outputs as outputs,
)
from towjax.systems.tug_towline_barge.model import (
    positions as positions,
)
from towjax.systems.tug_towline_barge.model import (
    quasi_velocities as quasi_velocities,
)
from towjax.systems.tug_towline_barge.model import (
    rudder_command as rudder_command,
)
from towjax.systems.tug_towline_barge.model import (
    ship_frame_line_forces as ship_frame_line_forces,
)
from towjax.systems.tug_towline_barge.model import (
    straight_towing_speed as straight_towing_speed,
)
from towjax.systems.tug_towline_barge.model import (
    straight_towing_surplus as straight_towing_surplus,
)
from towjax.systems.tug_towline_barge.model import (
    tug_hydrodynamic_forces as tug_hydrodynamic_forces,
)
from towjax.systems.tug_towline_barge.model import (
    vector_field as vector_field,
)
from towjax.systems.tug_towline_barge.model import (
    vector_field_lagrange as vector_field_lagrange,
)


def _entry():  # noqa: ANN202
    from towjax.systems.tug_towline_barge.entry import make_entry

    return make_entry()


_register_lazy("tug_towline_barge", _entry)
