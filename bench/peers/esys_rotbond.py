"""The benchmark problem in ESyS-Particle: RotSphere particles with 2D
computations, RotBondPrms bonds (normal, shear, bending and torsion
springs; rupture when any load passes its threshold), RotFrictionPrms
contacts, elastic walls (the upper one moved each step by a runnable),
local damping of translation and rotation. One worker process (ESyS runs a
master and its workers under MPI). Prints one JSON object.

    mpirun -np 2 esysparticle esys_rotbond.py DISCS STEPS DT
"""

import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
from lattice import BOND, CONTACT_STIFFNESS, DAMPING, FRICTION, MASS, PLATEN_SPEED, RADIUS, lattice  # noqa: E402

from esys.lsm import *  # noqa: E402,F401,F403
from esys.lsm.geometry import *  # noqa: E402,F401,F403
from esys.lsm.util import *  # noqa: E402,F401,F403


class MovePlaten(Runnable):
    """Moves the upper wall down by v dt before each step."""

    def __init__(self, sim, step):
        Runnable.__init__(self)
        self.sim, self.step = sim, step

    def run(self):
        self.sim.moveWallBy("upper", Vec3(0.0, -self.step, 0.0))


def main():
    discs, steps, dt = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    pos, bonds, top = lattice(discs)
    r, b = RADIUS, BOND
    sim = LsmMpi(numWorkerProcesses=1, mpiDimList=[1, 1, 1])
    sim.initNeighbourSearch(particleType="RotSphere", gridSpacing=2.5 * r, verletDist=0.3 * r)
    sim.force2dComputations(True)
    sim.setTimeStepSize(dt)
    xs = [p[0] for p in pos]
    sim.setSpatialDomain(BoundingBox(Vec3(min(xs) - 4 * r, -4 * r, -4 * r), Vec3(max(xs) + 4 * r, top + 4 * r, 4 * r)))
    t0 = time.perf_counter()
    # All at once (one by one, createParticle costs O(N) each: hours at 1e5).
    sim.createParticles([RotSphere(id=k, posn=Vec3(x, y, 0.0), radius=r, mass=MASS) for k, (x, y) in enumerate(pos)])
    t1 = time.perf_counter()
    sim.createConnections([TaggedIdConnection(i, j, 0) for i, j in bonds])
    print(f"particles {t1 - t0:.1f} s, connections {time.perf_counter() - t1:.1f} s", file=sys.stderr)
    sim.createInteractionGroup(RotBondPrms(
        name="bonds", normalK=b["normal_stiffness"], shearK=b["shear_stiffness"],
        torsionK=b["rotational_stiffness"], bendingK=b["rotational_stiffness"],
        normalBrkForce=b["tensile_strength"], shearBrkForce=b["shear_strength"],
        torsionBrkForce=b["moment_strength"], bendingBrkForce=b["moment_strength"], tag=0, scaling=False))
    sim.createInteractionGroup(RotFrictionPrms(name="friction", normalK=CONTACT_STIFFNESS, dynamicMu=FRICTION, staticMu=FRICTION,
                                               shearK=CONTACT_STIFFNESS * 2 / 7, scaling=False))
    sim.createExclusion("bonds", "friction")
    sim.createWall(name="lower", posn=Vec3(0.0, 0.0, 0.0), normal=Vec3(0.0, 1.0, 0.0))
    sim.createWall(name="upper", posn=Vec3(0.0, top, 0.0), normal=Vec3(0.0, -1.0, 0.0))
    sim.createInteractionGroup(NRotElasticWallPrms(name="lower_repel", wallName="lower", normalK=CONTACT_STIFFNESS))
    sim.createInteractionGroup(NRotElasticWallPrms(name="upper_repel", wallName="upper", normalK=CONTACT_STIFFNESS))
    sim.createInteractionGroup(LocalDampingPrms(name="damping", viscosity=DAMPING))
    sim.createInteractionGroup(RotLocalDampingPrms(name="rot_damping", viscosity=DAMPING))
    mover = MovePlaten(sim, PLATEN_SPEED * dt)  # kept alive: ESyS holds a bare pointer
    sim.addPreTimeStepRunnable(mover)
    sim.setNumTimeSteps(10 + steps)
    t2 = time.perf_counter()
    for _ in range(10):  # set-up and warm-up, as grainlink bench
        sim.runTimeStep()
    print(f"first 10 steps {time.perf_counter() - t2:.1f} s", file=sys.stderr)
    t = time.perf_counter()
    for _ in range(steps):
        sim.runTimeStep()
    wall = time.perf_counter() - t
    n = sim.getNumParticles()
    print("RESULT " + json.dumps({
        "code": "ESyS-Particle", "version": "2.3.5 (Debian)",
        "model": "RotSphere, RotBondPrms (separate thresholds), RotFrictionPrms, 2D computations, local damping, 1 worker",
        "discs": n, "bonds": len(bonds), "expected_bonds": len(bonds), "steps": steps, "threads": 1,
        "wall_s": wall, "particle_steps_per_s": n * steps / wall, "broken_bonds": None,
    }))
    sim.exit()


main()
