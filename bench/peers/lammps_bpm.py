"""The benchmark problem in LAMMPS, BPM package: atom_style bpm/sphere in
2D, bond_style bpm/rotational (normal, shear, bending and twist springs;
rupture by the linear sum F_n/F_n^c + F_s/F_s^c + M_b/M_b^c + M_t/M_t^c ≥ 1),
granular Hooke contacts with friction, granular walls (the upper one a
moving region). Prints one JSON object.

    python lammps_bpm.py DISCS STEPS DT
"""

import json
import sys
import time

import lammps

from lattice import BOND, CONTACT_STIFFNESS, FRICTION, MASS, PLATEN_SPEED, RADIUS, lattice


def main():
    discs, steps, dt = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    pos, bonds, top = lattice(discs)
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    xs, ys = [p[0] for p in pos], [p[1] for p in pos]
    c = lmp.command
    c("units si")
    c("dimension 2")
    c("boundary f f p")
    c("atom_style bpm/sphere")
    c("special_bonds lj 0.0 1.0 1.0 coul 0.0 1.0 1.0")  # for create_bonds
    c("newton on off")
    c(f"comm_modify vel yes cutoff {4 * RADIUS}")
    c(f"region box block {min(xs) - 2 * RADIUS} {max(xs) + 2 * RADIUS} {-RADIUS} {top + 2 * RADIUS} {-RADIUS} {RADIUS}")
    c("create_box 1 box bond/types 1 extra/bond/per/atom 6 extra/special/per/atom 24")
    n = len(pos)
    flat = [v for p in pos for v in (p[0], p[1], 0.0)]
    lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, flat)
    c(f"set group all diameter {2 * RADIUS}")
    c(f"set group all mass {MASS}")
    c(f"neighbor {0.3 * RADIUS} bin")  # the same skin as grainlink
    c(f"pair_style gran/hooke/history {CONTACT_STIFFNESS} NULL 0.0 NULL {FRICTION} 0")
    c("pair_coeff * *")
    c(f"create_bonds many all all 1 0.0 {2 * RADIUS * 1.0001}")
    c("special_bonds lj 0.0 1.0 1.0 coul 1.0 1.0 1.0")  # BPM: no contact force across a bond
    b = BOND
    c("bond_style bpm/rotational")
    c(f"bond_coeff 1 {b['normal_stiffness']} {b['shear_stiffness']} {b['rotational_stiffness']} {b['rotational_stiffness']} "
      f"{b['tensile_strength']} {b['shear_strength']} {b['moment_strength']} {b['moment_strength']} 0.0 0.0 0.0 0.0")
    c("fix integrate all nve/bpm/sphere disc")
    c("fix plane all enforce2d")
    c(f"fix lower all wall/gran hooke/history {CONTACT_STIFFNESS} NULL 0.0 NULL {FRICTION} 0 yplane 0.0 NULL")
    c(f"variable dy equal -{PLATEN_SPEED}*step*dt")
    c(f"region upper plane 0.0 {top} 0.0 0.0 -1.0 0.0 move NULL v_dy NULL units box")
    c(f"fix upper all wall/gran/region hooke/history {CONTACT_STIFFNESS} NULL 0.0 NULL {FRICTION} 0 region upper")
    c(f"timestep {dt}")
    c("thermo 0")
    c("run 10")  # set-up and warm-up, as grainlink bench
    nbonds = lmp.extract_global("nbonds")
    t = time.perf_counter()
    c(f"run {steps} pre no post no")
    wall = time.perf_counter() - t
    left = lmp.extract_global("nbonds")
    print(json.dumps({
        "code": "LAMMPS",
        "version": str(lmp.version()),
        "model": "bpm/sphere + bond bpm/rotational (linear-sum rupture) + gran/hooke/history, 2D",
        "discs": n,
        "bonds": int(nbonds),
        "expected_bonds": len(bonds),
        "steps": steps,
        "threads": 1,
        "wall_s": wall,
        "particle_steps_per_s": n * steps / wall,
        "broken_bonds": int(nbonds) - int(left),
    }))
    lmp.close()


if __name__ == "__main__":
    main()
