"""Coupled towing systems, one folder each, registered by name (``towjax.core.registry``).

Built-in systems (importing this package registers them):

- ``tug_towline_barge``: Fitriadhy & Yasukawa (2011), MMG tug, lumped-mass towline, barge.
- ``yoon_kim_2012``: Yoon & Kim (2012), 6-DOF tug, elastic multi-element towline, barge.
- ``towed_barge_waves``: seeds 002/003, a barge towed in waves on a spring towline or a bridle.
- ``towfish_two_stage``: the two-stage towfish with digital PID stern planes (seed 004, 2005).

To add one, see ``towjax.core.registry`` (a folder here, one import line below, its tests).
"""

from towjax.systems import towed_barge_waves as towed_barge_waves  # noqa: F401,E402  (registers it)
from towjax.systems import towfish_two_stage as towfish_two_stage  # noqa: F401, E402  (registers it)
from towjax.systems import tug_towline_barge as tug_towline_barge  # noqa: F401  (registers it)
from towjax.systems import yoon_kim_2012 as yoon_kim_2012  # noqa: F401,E402  (registers it)
