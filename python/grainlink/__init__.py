"""grainlink: discrete element simulation of cohesive granular media.

Discs glued by bonds that carry force and moment (Delenne, El Youssoufi &
Bénet, C. R. Mécanique 330, 2002), broken by a rupture criterion, then
touching and rubbing as frictional contacts. All quantities are SI.
"""

from grainlink._core import InputError, SimulationError, __version__
from grainlink import laws
from grainlink.sample import Material, Platen, Sample
from grainlink.simulation import BondBroken, Energy, Simulation
from grainlink import samples
from grainlink import compression
from grainlink import materials
from grainlink import lab
from grainlink.scenario import Scenario
from grainlink.results import Results

__all__ = [
    "BondBroken",
    "Energy",
    "InputError",
    "Material",
    "Platen",
    "Results",
    "Scenario",
    "Sample",
    "Simulation",
    "SimulationError",
    "laws",
    "samples",
    "compression",
    "lab",
    "materials",
    "__version__",
]
