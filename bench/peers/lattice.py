"""The benchmark problem, the same for every code: the bonded hexagonal
lattice of `grainlink bench` (side × side discs of radius 4 mm, rows √3 R
apart, odd rows shifted by R, every tangent pair bonded) between a fixed
lower platen at y = 0 and an upper one at the top of the lattice moving
down at 0.05 m/s. Pure Python: it runs in any peer's interpreter."""

import math

RADIUS = 0.004  # m
DENSITY = 2700.0  # kg/m³ (aluminium, MODEL.md)
LENGTH = 0.06  # m, out-of-plane length of the paper's cylinders
MASS = DENSITY * math.pi * RADIUS**2 * LENGTH  # kg, one disc
INERTIA = 0.5 * MASS * RADIUS**2  # kg·m², one disc
BOND = dict(  # MODEL.md, Eq. (4) and Eq. (5)
    normal_stiffness=10.8e6,  # N/m (traction; peers have one normal stiffness)
    shear_stiffness=4.2e6,  # N/m
    rotational_stiffness=101.0,  # N·m/rad
    tensile_strength=1500.0,  # N
    shear_strength=900.0,  # N
    moment_strength=2.9,  # N·m
)
CONTACT_STIFFNESS = 200e6  # N/m
FRICTION = 0.3
PLATEN_SPEED = 0.05  # m/s
DAMPING = 0.7  # Cundall's local damping, where the code has it


def side_for(discs):
    return max(2, round(math.sqrt(discs)))


def lattice(discs):
    """(positions [(x, y)], bonds [(i, j)], top y of the upper platen) for about `discs` discs."""
    side = side_for(discs)
    r = RADIUS
    pos = []
    for row in range(side):
        for col in range(side):
            pos.append((r + 2 * r * col + (r if row % 2 else 0.0), r + r * math.sqrt(3.0) * row))
    bonds = []
    for row in range(side):
        for col in range(side):
            k = row * side + col
            if col + 1 < side:
                bonds.append((k, k + 1))
            if row + 1 < side:
                for c in ((col - 1, col) if row % 2 == 0 else (col, col + 1)):
                    if 0 <= c < side:
                        bonds.append((k, (row + 1) * side + c))
    top = r + r * math.sqrt(3.0) * (side - 1) + r
    return pos, bonds, top
