"""Build a particle system from numpy arrays, step it, and read its arrays back.

A volley of balls leaves the same point with different velocities under
gravity alone (no ground): each flies on a parabola, which rk4 follows to
rounding error. Units are SI: m, s, kg.

    .venv/bin/python examples/numpy_system.py
"""

import numpy as np

import motes

n = 5
x0 = np.tile([0.0, 1.0, 0.0], (n, 1))  # (n, 3) m: all from 1 m up
angles = np.linspace(20.0, 80.0, n) * np.pi / 180
speed = 6.0  # m/s
v0 = speed * np.stack([np.cos(angles), np.sin(angles), np.zeros(n)], axis=1)  # (n, 3) m/s
masses = np.linspace(0.1, 0.5, n)  # kg: gravity does not care

ps = motes.ParticleSystem(dim=3)
ps.add_particles(x0, v0, masses=masses)
ps.add_force(motes.Gravity(g=(0.0, -9.81, 0.0)))
ps.step(1e-3, integrator="rk4", steps=500)  # 0.5 s

x = ps.positions  # (n, 3) m, a new array
v = ps.velocities  # (n, 3) m/s
print(f"{ps.n} balls, t = {ps.time!r} s, g = [0.0, -9.81, 0.0] m/s²")
for i in range(n):
    print(f"ball {i}: x0 = {x0[i].tolist()} m, v0 = {v0[i].tolist()} m/s -> x = {x[i].tolist()} m")
highest = int(np.argmax(x[:, 1]))
print(
    f"highest now: ball {highest} at y = {x[highest, 1]:.3f} m; its speed {np.linalg.norm(v[highest]):.3f} m/s"
)
