"""Energy conservation of the pymunk engine's integration (no damping, no friction).

pymunk moves bodies before it applies forces; evaluating the forces at the positions it is about
to move to turns its step into leapfrog (see simulators/pymunk2d/world.py). Leapfrog conserves
the energy of a dense elastic assembly up to a bounded O(dt^2) error; the explicit Euler that the
naive use of pymunk would give gains energy every step instead. Energy at step n: contact and
wall springs at x_n, kinetic energy with v_n = (u_{n-1/2} + u_{n+1/2}) / 2.

The assembly is compacted without friction (so it stays jammed when tested without friction) and
set vibrating with random velocities and spins, at the default timestep (dt_factor 0.2).
(A frictional packing released to friction 0 instead rearranges violently; its energy error is
then bounded and oscillating, about 1% / 0.3% / 0.1% at dt_factor 0.2 / 0.1 / 0.05.)
"""

import numpy as np

from simulators.packing import Material, Packing
from simulators.pymunk2d.law import wall_overlap
from simulators.pymunk2d.simulator import PymunkDEM, timestep
from simulators.pymunk2d.world import World
from simulators.spec import PackingSpec, RadiusSpec

STILL = np.zeros((2, 2))


def _energy(world, x, v, w):
    r, m = world.radii, world.masses
    mat = world.material
    d = x[world.cj] - x[world.ci]
    ov = np.maximum(r[world.ci] + r[world.cj] - np.linalg.norm(d, axis=1), 0.0)
    wov = np.maximum(wall_overlap(x, r, world.box), 0.0)
    kinetic = 0.5 * np.sum(m[:, None] * v**2) + 0.5 * np.sum(0.5 * m * r**2 * w**2)
    return kinetic + 0.5 * mat.kn * np.sum(ov**2) + 0.5 * mat.kw * np.sum(wov**2)


def test_dense_assembly_conserves_energy():
    spec = PackingSpec(n=60, radius=RadiusSpec("uniform", 0.08, 0.12), seed=7,
                       material=Material(kn=1e8, ks=5e7, friction=0.0))
    pk = PymunkDEM().make_packing(spec)
    rng = np.random.default_rng(7)
    mat = Material(kn=1e8, ks=5e7, friction=0.0, damping=0.0)
    pk = Packing(positions=pk.positions, radii=pk.radii, box=pk.box, material=mat, stress=pk.stress,
                 velocities=rng.normal(0.0, 0.05, (pk.n, 2)), spins=rng.normal(0.0, 0.5, (pk.n, 1)))
    world = World(pk, mat, timestep(pk.radii, mat, 0.2), skin=0.02)
    energies = []
    x, u_prev, w_prev = world.bodies.state()
    world.step(STILL)
    for _ in range(10000):
        x, u, w = world.bodies.state()               # x_n, u_{n+1/2} is what pymunk holds now
        energies.append(_energy(world, x, 0.5 * (u + u_prev), 0.5 * (w + w_prev)))
        u_prev, w_prev = u, w
        world.step(STILL)
    e = np.array(energies)
    kinetic0 = 0.5 * np.sum(pk.masses[:, None] * pk.velocities**2)
    drift = np.max(np.abs(e - e[0]))
    assert drift < 1e-3 * e[0]                       # issue 3's criterion, on the total energy
    assert drift < 0.02 * kinetic0                   # measured 0.8% of the vibration energy
