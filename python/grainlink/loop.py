"""The run loop and its stop conditions, one for every command.

``run_loop(sim, stops, on_chunk)`` advances a :class:`~grainlink.simulation.Simulation`
in chunks of steps up to the next check, calls ``on_chunk(sim)`` after each
(records, snapshots, progress) and stops at the first condition of
:class:`StopConditions` reached, which it returns by name. ``grainlink
run`` (runner.py), ``compress`` and ``reproduce`` (compression.py), the
doublet laboratory (lab.py), the material tests (material_drive.py: a row of
the curve and the servo targets by ``on_chunk`` and ``before_chunk``) and
``Simulation.run_until`` all run through it.

The engine's results do not depend on how the steps are cut into chunks
(``Simulation.run`` is bitwise the same in one call or many); the checks,
and so the step a run stops at, fall every ``every`` steps counted from the
step ``origin``, and never past ``max_steps`` or ``duration``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from grainlink._core import InputError

if TYPE_CHECKING:
    from grainlink.simulation import Simulation

#: The names ``run_loop`` returns, in the order the conditions are checked.
REASONS = ("until", "max_steps", "duration", "broken_bonds", "platen_travel", "force_drop")


@dataclass
class StopConditions:
    """When a run stops (SI units); a condition left None does not apply.

    until: a callable(sim) → bool, checked first (a caller's own condition);
    max_steps: the step count (since the simulation's start) to stop at;
    duration: the simulated time to stop at (s); broken_bonds: stop once this
    many bonds have broken; platen: the platen watched by platen_travel and
    force_drop; platen_travel: stop when the watched platen has travelled
    this far along its normal (m); force_drop: stop when, after a rupture,
    the watched platen's compressive force falls below this fraction of its
    peak; every: steps between two checks, counted from the step origin.
    peak_force is the run's state, not a condition: the watched platen's
    largest compressive force at the checks so far (N; a restart sets it)."""

    until: Callable[[Any], bool] | None = None
    max_steps: int | None = None
    duration: float | None = None
    broken_bonds: int | None = None
    platen: int | None = None
    platen_travel: float | None = None
    force_drop: float | None = None
    every: int = 1
    origin: int = 0
    peak_force: float = 0.0
    _normal: Any = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if isinstance(self.every, bool) or not isinstance(self.every, int) or self.every < 1:
            raise InputError(f"invalid every: got {self.every!r}, expected a step count ≥ 1 between two checks")

    def travel(self, sim: Simulation) -> float:
        """The watched platen's travel along its inward normal (m)."""
        if self._normal is None:  # a platen's normal does not change: its unit vector computed once
            assert self.platen is not None  # a travel is asked of a watched platen only
            n = np.asarray(sim.platens[self.platen].normal, dtype=np.float64)
            self._normal = n / np.linalg.norm(n)
        return float(sim.platen_displacements[self.platen] @ self._normal)

    def observe(self, sim: Simulation) -> None:
        """Updates peak_force with the watched platen's force now."""
        if self.platen is not None:
            self.peak_force = max(self.peak_force, float(sim.platen_normal_forces[self.platen]))

    def reached(self, sim: Simulation) -> str | None:
        """The first condition reached now (a name of REASONS), or None."""
        if self.until is not None and self.until(sim):
            return "until"
        if self.max_steps is not None and sim.step >= self.max_steps:
            return "max_steps"
        if self.duration is not None and sim.time >= self.duration * (1 - 1e-12):
            return "duration"
        broken = sim.broken_bonds if self.broken_bonds is not None or self.force_drop is not None else 0
        if self.broken_bonds is not None and broken >= self.broken_bonds:
            return "broken_bonds"
        if self.platen is not None:
            if self.platen_travel is not None and abs(self.travel(sim)) >= self.platen_travel:
                return "platen_travel"
            if self.force_drop is not None and broken > 0 and \
                    sim.platen_normal_forces[self.platen] < self.force_drop * self.peak_force:
                return "force_drop"
        return None

    def steps_to_check(self, sim: Simulation, marks: Sequence[int] = ()) -> int:
        """Steps to the next check, never past max_steps, the duration or a
        multiple of one of ``marks`` (step intervals, e.g. snapshots); at least 1."""
        n = self.every - (sim.step - self.origin) % self.every
        if self.max_steps is not None:
            n = min(n, self.max_steps - sim.step)
        if self.duration is not None:
            n = min(n, max(1, math.ceil((self.duration - sim.time) / sim.dt - 1e-9)))
        for m in marks:
            if m:
                n = min(n, m - sim.step % m)
        return max(1, n)


def run_loop(sim: Simulation, stops: StopConditions, on_chunk: Callable[[Any], None] | None = None, *,
             before_chunk: Callable[[Any], None] | None = None, marks: Sequence[int] = (),
             halt: Callable[[], bool] | None = None, check_first: bool = False) -> str | None:
    """Runs ``sim`` until a stop condition is reached and returns its name
    (``REASONS``), or None when ``halt()`` said so (checked before each
    chunk: a Ctrl-C caught). Each round: ``before_chunk(sim)``, the steps to
    the next check, the watched platen's peak updated, ``on_chunk(sim)``,
    the conditions. ``check_first``: the conditions are checked once before
    any step (a run resumed from a state may already be done). A
    SimulationError of the engine propagates, the records of the chunks
    before it made."""
    reason = stops.reached(sim) if check_first else None
    while reason is None:
        if halt is not None and halt():
            return None
        if before_chunk is not None:
            before_chunk(sim)
        sim.run(stops.steps_to_check(sim, marks))
        stops.observe(sim)
        if on_chunk is not None:
            on_chunk(sim)
        reason = stops.reached(sim)
    return reason
