"""The benchmark problem in YADE: spheres held in the plane (blockedDOFs
'zXY'), CohFrictMat bonds (Law2_ScGeom6D_CohFrictPhys_CohesionMoment:
normal, shear and bending springs, rupture by normal and shear cohesion),
frictional contacts, walls (the upper one moving), Cundall's local damping
in NewtonIntegrator. Run by yade's own interpreter; prints one JSON object.

    yade -n -x -j1 yade_cohesive.py DISCS STEPS DT
"""

import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # yade sets __file__ to itself
from lattice import BOND, CONTACT_STIFFNESS, DAMPING, FRICTION, MASS, PLATEN_SPEED, RADIUS, lattice  # noqa: E402

from yade import O, utils  # noqa: E402
from yade.wrapper import *  # noqa: E402,F401,F403


def main():
    discs, steps, dt = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    pos, bonds, top = lattice(discs)
    r, b = RADIUS, BOND
    volume = 4.0 / 3.0 * 3.141592653589793 * r**3
    # YADE's Ip2_CohFrictMat: k_n = E R (equal spheres), k_s = poisson k_n,
    # k_r = alphaKr k_s R², adhesions = cohesion × R² (N).
    bond_mat = CohFrictMat(
        young=b["normal_stiffness"] / r, poisson=b["shear_stiffness"] / b["normal_stiffness"],
        frictionAngle=__import__("math").atan(FRICTION), density=MASS / volume,
        isCohesive=True, normalCohesion=b["tensile_strength"] / r**2, shearCohesion=b["shear_strength"] / r**2,
        momentRotationLaw=True, alphaKr=b["rotational_stiffness"] / (b["shear_stiffness"] * r**2), alphaKtw=0.0,
        etaRoll=-1.0, fragile=True,
    )
    O.materials.append(bond_mat)
    wall_mat = O.materials.append(CohFrictMat(young=CONTACT_STIFFNESS / r, poisson=0.2857, frictionAngle=__import__("math").atan(FRICTION), isCohesive=False, density=1000))
    ids = [O.bodies.append(utils.sphere((x, y, 0.0), r, material=bond_mat, fixed=False)) for x, y in pos]
    for i in ids:
        O.bodies[i].state.blockedDOFs = "zXY"
    lower = O.bodies.append(utils.wall(0.0, axis=1, sense=1, material=wall_mat))
    upper = O.bodies.append(utils.wall(top, axis=1, sense=-1, material=wall_mat))
    O.bodies[upper].state.vel = (0.0, -PLATEN_SPEED, 0.0)
    ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False)
    ig2 = Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=1.0001)
    bo1 = Bo1_Sphere_Aabb(aabbEnlargeFactor=1.0001)
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([bo1, Bo1_Wall_Aabb()], verletDist=0.3 * r),
        InteractionLoop([ig2, Ig2_Wall_Sphere_ScGeom()], [ip2], [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(useIncrementalForm=True, always_use_moment_law=True), Law2_ScGeom_FrictPhys_CundallStrack()]),
        NewtonIntegrator(damping=DAMPING, gravity=(0, 0, 0)),
    ]
    O.dt = dt
    O.run(1, True)  # bonds made at the touching pairs, then normal detection
    ig2.interactionDetectionFactor = 1.0
    bo1.aabbEnlargeFactor = 1.0
    nbonds = sum(1 for i in O.interactions if i.isReal and isinstance(i.phys, CohFrictPhys) and i.phys.cohesionBroken is False)
    O.run(9, True)  # warm-up, as grainlink bench (10 steps in all)
    t = time.perf_counter()
    O.run(steps, True)
    wall = time.perf_counter() - t
    left = sum(1 for i in O.interactions if i.isReal and isinstance(i.phys, CohFrictPhys) and i.phys.cohesionBroken is False)
    print("RESULT " + json.dumps({
        "code": "YADE",
        "version": str(__import__("yade.config", fromlist=["version"]).version),
        "model": "CohFrictMat, Law2_ScGeom6D_CohFrictPhys_CohesionMoment, spheres held in the plane, local damping",
        "discs": len(ids), "bonds": nbonds, "expected_bonds": len(bonds), "steps": steps, "threads": 1,
        "wall_s": wall, "particle_steps_per_s": len(ids) * steps / wall, "broken_bonds": nbonds - left,
    }))


main()
