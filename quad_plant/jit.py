"""The plant's RK4 compiled by Numba for many runs: the batch engine's optional fast path.

``pip install -e '.[jit]'`` installs Numba; without it (or with ``QUADSIL_JIT=0``) the
batch engine integrates with NumPy (``model.step_many``). Compiled is ``model._rk4``
itself, the scalar plant's loop, applied to each run in turn: the same operations in the
same order, so each run's step equals ``model.step`` to the bit, where NumPy's path
differs by a few ulps (tests/test_batch.py). Compiling takes a few seconds once; Numba keeps the result
in __pycache__ for the next process.
"""

from __future__ import annotations

import os
from typing import Any, Callable

import numpy as np

from quad_contract.vehicle import QuadParams, rotor_speeds_many, wrench_many
from quad_plant import model

try:
    import numba
except ImportError:  # the optional extra is not installed: NumPy integrates
    numba = None

KERNELS = ("numba", "numpy")

if numba is not None:
    _rk4 = numba.njit(cache=True)(model._rk4)

    @numba.njit(cache=True)
    def _columns(x: np.ndarray, held: np.ndarray, dt: float, substeps: int) -> np.ndarray:
        out = np.empty_like(x)
        for i in range(x.shape[1]):
            terms = model._HeldTerms(held[0, i], held[1, i], held[2, i], held[3, i], held[4, i],
                                     held[5, i], held[6, i], held[7, i], held[8, i], held[9, i])
            state = (x[0, i], x[1, i], x[2, i], x[3, i], x[4, i], x[5, i], x[6, i], x[7, i],
                     x[8, i], x[9, i], x[10, i], x[11, i])
            stepped = _rk4(state, terms, dt, substeps)
            for j in range(12):
                out[j, i] = stepped[j]
        return out


def step_many(x: np.ndarray, u: np.ndarray, p: QuadParams, dt: float, substeps: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """``model.step_many`` compiled (kernel() must not be None): (12, N) states, (4, N)
    rotor speeds."""
    w = rotor_speeds_many(u, p)
    u1, u2, u3, u4 = wrench_many(w, p)
    w_r = -w[0] + w[1] - w[2] + w[3]
    ix, iy, iz, jr = p.inertia_x, p.inertia_y, p.inertia_z, p.rotor_inertia
    held = np.array(np.broadcast_arrays(   # _HeldTerms' rows, in model.step's own order
        u1 / p.mass, p.gravity, u2 / ix, (iy - iz) / ix, w_r * jr / ix,
        u3 / iy, (iz - ix) / iy, w_r * jr / iy, u4 / iz, (ix - iy) / iz))
    return _columns(np.ascontiguousarray(x, float), held, dt, substeps), w


def stepper() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """The step_many the batch engine uses now: this module's, or model's (NumPy)."""
    return step_many if kernel() is not None else model.step_many


def kernel() -> Callable[..., np.ndarray] | None:
    """The compiled columns(x (12, N), held (10, N), dt, substeps), or None: Numba is not
    installed, or QUADSIL_JIT=0 asks for NumPy."""
    if numba is None or os.environ.get("QUADSIL_JIT", "1") == "0":
        return None
    return _columns


def kernel_name() -> str:
    """What model.step_many integrates with now: numba or numpy."""
    return "numba" if kernel() is not None else "numpy"


def warm() -> None:
    """Compile (or load from the cache) now: a campaign does it once before it forks its runs."""
    columns: Any = kernel()
    if columns is not None:
        columns(np.zeros((12, 1)), np.zeros((10, 1)), 0.001, 1)
