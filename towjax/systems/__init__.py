"""Coupled towing systems, one folder each, registered by name (``towjax.core.registry``).

Built-in systems (importing this package registers them):

- ``tug_towline_barge``: Fitriadhy & Yasukawa (2011), MMG tug, lumped-mass towline, barge.
- ``towfish_two_stage``: the two-stage towfish with digital PID stern planes (seed 004, 2005).

To add one, see ``towjax.core.registry`` (a folder here, one import line below, its tests).
"""

from towjax.systems import towfish_two_stage as towfish_two_stage  # noqa: F401, E402  (registers it)
from towjax.systems import tug_towline_barge as tug_towline_barge  # noqa: F401  (registers it)
