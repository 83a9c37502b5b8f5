"""grainlink: discrete element simulation of cohesive granular media.

Discs glued by bonds that carry force and moment (Delenne, El Youssoufi &
Bénet, C. R. Mécanique 330, 2002), broken by a rupture criterion, then
touching and rubbing as frictional contacts. All quantities are SI.

The names below are imported on first use (PEP 562), so that a command that
needs only the engine (`grainlink bench`) does not load numpy, pydantic or
matplotlib: 14 MB less peak memory (33 MB against 47 at 100 discs).
"""

import importlib
from typing import TYPE_CHECKING, Any

from grainlink._core import InputError as InputError, SimulationError as SimulationError, __version__ as __version__

if TYPE_CHECKING:  # what the first use imports, for type checkers (test_stub.py: the same as _LAZY)
    from grainlink import compression as compression, lab as lab, laws as laws, materials as materials
    from grainlink import samples as samples, schema as schema, tests as tests
    from grainlink.campaign import Campaign as Campaign
    from grainlink.fit import Fit as Fit
    from grainlink.results import Results as Results
    from grainlink.sample import Material as Material, Platen as Platen, Sample as Sample
    from grainlink.scenario import Scenario as Scenario
    from grainlink.simulation import BondBroken as BondBroken, Energy as Energy, Simulation as Simulation

# Where each public name is defined.
_LAZY = {
    "laws": "grainlink.laws",
    "schema": "grainlink.schema",
    "samples": "grainlink.samples",
    "compression": "grainlink.compression",
    "materials": "grainlink.materials",
    "lab": "grainlink.lab",
    "tests": "grainlink.tests",
    "Material": "grainlink.sample",
    "Platen": "grainlink.sample",
    "Sample": "grainlink.sample",
    "BondBroken": "grainlink.simulation",
    "Energy": "grainlink.simulation",
    "Simulation": "grainlink.simulation",
    "Scenario": "grainlink.scenario",
    "Results": "grainlink.results",
    "Fit": "grainlink.fit",
    "Campaign": "grainlink.campaign",
}

__all__ = sorted(["InputError", "SimulationError", "__version__", *_LAZY])


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'grainlink' has no attribute {name!r}")
    loaded = importlib.import_module(module)
    value = loaded if module == f"grainlink.{name}" else getattr(loaded, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
