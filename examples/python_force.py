"""A force written in Python: any function of whole arrays.

A bob on an ideal spring to the origin, ``f = −k x``, given as a Python
function instead of an engine force; velocity Verlet keeps its energy
bounded. The closed form is ``x(t) = A cos(ω t)`` with ``ω = sqrt(k/m)``.
Units are SI: N/m, kg, m, s.

    .venv/bin/python examples/python_force.py
"""

import numpy as np

import motes

k = 40.0  # N/m
m = 0.25  # kg
amplitude = 0.1  # m


def spring_to_origin(x: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
    """Forces (N) on every particle, from positions (m), velocities (m/s) and time (s)."""
    return -k * x


ps = motes.ParticleSystem(dim=2)
ps.add_particles([[amplitude, 0.0]], masses=m)
ps.add_force(spring_to_origin)  # wrapped as motes.ForceField
e0 = ps.kinetic_energy() + 0.5 * k * float(np.sum(ps.positions**2))
ps.step(1e-4, integrator="verlet", steps=20_000)  # 2 s
e1 = ps.kinetic_energy() + 0.5 * k * float(np.sum(ps.positions**2))

print(f"k = {k} N/m, m = {m} kg, amplitude = {amplitude} m, t = {ps.time!r} s")
print(f"x = {float(ps.positions[0, 0])!r} m")
print(f"energy {e0:.9f} J -> {e1:.9f} J")
