"""coilc's dynamics from NumPy: one state, a batch, and a check of one
algorithm against another (forward dynamics inverts inverse dynamics).

Run: python examples/python/dynamics.py
"""

import time

import numpy as np

import coilc

arm = coilc.Model.builtin("puma560")
q = np.zeros(arm.dof)
print(arm, "holding torque at q = 0 (N·m):", arm.gravity(q).round(3))
print("mass matrix diagonal (kg·m²):", np.diag(arm.crba(q)).round(4))
print("tool position (m):", arm.forward_kinematics(q)[:3, 3])

rng = np.random.default_rng(0)
n = 100_000
qs, qds, qdds = (rng.uniform(-2, 2, (n, arm.dof)) for _ in range(3))
start = time.perf_counter()
tau = arm.rnea(qs, qds, qdds)  # the loop runs in Rust, GIL released
dt = time.perf_counter() - start
print(f"{n} inverse-dynamics states in {dt * 1e3:.1f} ms ({dt / n * 1e9:.0f} ns each)")
err = np.max(np.abs(arm.aba(qs, qds, tau) - qdds))
print(f"aba(rnea(q̈)) reproduces q̈ to {err:.1e} rad/s²")
