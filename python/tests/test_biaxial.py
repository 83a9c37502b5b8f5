"""The biaxial test's side walls (the engine's contact servo,
grainlink.material_biaxial.side_wall_control): the same bits on any number
of threads, as every result of the engine."""

import numpy as np

from grainlink import samples
from grainlink.material_tests import Geometry
from grainlink.sample import Platen
from grainlink.simulation import Simulation


def test_contact_servo_walls_give_the_same_bits_on_one_and_two_threads():
    """A 5 184-disc lattice (past the 4 096 grains from which the engine's
    passes go parallel) squeezed by the upper platen between two contact
    servos held at 20 kN: positions, platen forces and travels after 3 000
    steps are bitwise equal on 1 and 2 threads (the servos read their
    contacts in the one sequential pass over the platen contacts), and the
    servos hold their target within 0.1%."""
    lat = samples.hexagonal_lattice(72, 72)
    g = Geometry.of(lat, 0.06)
    control = {"type": "contact_servo", "target": 2e4, "fraction": 1.0, "max_speed": 0.05}

    def run(threads):
        platens = [Platen(point=(0.0, g.ymin), normal=(0.0, 1.0)),
                   Platen(point=(0.0, g.ymax), normal=(0.0, -1.0), velocity=(0.0, -0.05)),
                   Platen(point=(g.xmin, 0.0), normal=(1.0, 0.0), control=dict(control)),
                   Platen(point=(g.xmax, 0.0), normal=(-1.0, 0.0), control=dict(control))]
        sim = Simulation(lat, platens=platens, local_damping=0.7, threads=threads)
        sim.run(3000)
        return sim.positions.copy(), sim.platen_normal_forces.copy(), sim.platen_displacements.copy()

    one, two = run(1), run(2)
    for a, b in zip(one, two):
        assert np.array_equal(a, b)
    assert np.allclose(one[1][2:], 2e4, rtol=1e-3)
