"""The system interface, the registry of systems, shared types and conventions.

- ``towjax.core.system``: ``System`` (the base of every coupled model), ``Channel``, ``Column``;
- ``towjax.core.registry``: ``SystemEntry`` (with its ``Configuration``, ``TuneSpec``,
  ``Stability`` and ``Outputs``), ``register``, ``get``, ``Case``,
  ``SimulationOptions``, ``ConfigError``, ``case_key``.

Conventions everywhere: SI units and radians inside the code; degrees, knots and ratios only at
the edges (configuration keys, display columns), with names that say so.
"""

from towjax.core.registry import (
    DEFAULT_SYSTEM as DEFAULT_SYSTEM,
)
from towjax.core.registry import (
    Case as Case,
)
from towjax.core.registry import (
    ConfigError as ConfigError,
)
from towjax.core.registry import (
    Configuration as Configuration,
)
from towjax.core.registry import (
    Outputs as Outputs,
)
from towjax.core.registry import (
    SimulationOptions as SimulationOptions,
)
from towjax.core.registry import (
    Stability as Stability,
)
from towjax.core.registry import (
    SystemEntry as SystemEntry,
)
from towjax.core.registry import (
    TuneSpec as TuneSpec,
)
from towjax.core.registry import (
    case_key as case_key,
)
from towjax.core.registry import (
    get as get,
)
from towjax.core.registry import (
    register as register,
)
from towjax.core.system import Channel as Channel
from towjax.core.system import Column as Column
from towjax.core.system import System as System
