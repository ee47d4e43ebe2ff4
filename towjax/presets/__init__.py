"""Data files of the seed papers (package data), read by the systems that use them.

This package keeps only data several systems share: ``fitriadhy_yasukawa_2011.toml`` (seed 000's
ships, propeller, rudder and MMG derivatives; the tug-towline-barge system builds its parameters
from it, the towed barge in waves takes its hull derivatives and seed 001 its rudder from it),
``sea_state_codes.toml`` (the environment layer's sea-state table) and ``hydro/`` (the BEM
databases of ``towjax.hydro``). A system's own presets live in its folder
(``towjax/systems/<name>/*.toml``) and are read with ``load(name, package=__package__)``.
"""

from __future__ import annotations

import copy
import tomllib
from functools import cache
from importlib import resources
from typing import Any

FITRIADHY_2011 = "fitriadhy_yasukawa_2011.toml"


@cache
def _load(name: str, package: str) -> dict[str, Any]:
    with resources.files(package).joinpath(name).open("rb") as fh:
        return tomllib.load(fh)


def load(name: str = FITRIADHY_2011, package: str = __name__) -> dict[str, Any]:
    """The raw table of TOML data file ``name`` of ``package`` (default: this package's seed 000
    file). Cached: treat the result as read-only (``copy.deepcopy`` it to change it)."""
    return _load(name, package)


def load_copy(name: str = FITRIADHY_2011, package: str = __name__) -> dict[str, Any]:
    """A deep copy of ``load(name, package)``, free to change."""
    return copy.deepcopy(_load(name, package))


__all__ = ["FITRIADHY_2011", "load", "load_copy"]
