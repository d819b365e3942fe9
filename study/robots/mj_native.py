"""MuJoCo's C step callable from numba kernels, so a control period's physics sub-steps and the
elastic transmission between them run in one compiled call.

The Python binding's ``mujoco.mj_step(m, d)`` costs ~0.4 us of call overhead on top of the C
function, and the Python loop around it adds a numba dispatch per sub-step for the transmission
(`study.robots.plant._transmission_rows`). Here the same C function, ``mj_step`` of the
``libmujoco`` shipped inside the ``mujoco`` package, is registered with LLVM under its own name
and declared to numba as an external function of ``(mjModel*, mjData*)``; a kernel passes it
the addresses of the binding's ``MjModel`` / ``MjData`` (their ``_address``). The physics is the
same function on the same data, so the results are bit-identical to the binding's loop
(tests/test_plant_native_step.py).

Where the library or the addresses cannot be found (another build of the bindings),
`AVAILABLE` is False and the plant keeps the Python loop. MuJoCo's errors (``mju_error``: an
arena overflow, not reached by the robots here) are not turned into Python exceptions on this
path; its warnings (an unstable simulation) are recorded in ``mjData.warning`` as on the other.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import mujoco
from numba import types

SYMBOL = "phri_study_mj_step"
"""The name the C function is registered under (not MuJoCo's own, so no other library's
``mj_step`` can be picked up by the linker)."""

mj_step = types.ExternalFunction(SYMBOL, types.void(types.intp, types.intp))
"""``mj_step(const mjModel* m, mjData* d)`` for numba kernels, the two pointers passed as
addresses (intp: the same registers on a 64-bit ABI); call only if `AVAILABLE`."""


def _register() -> bool:
    """Find ``mj_step`` in the package's libmujoco and register its address with LLVM."""
    import llvmlite.binding as llvm

    if ctypes.sizeof(ctypes.c_void_p) != 8:
        return False
    if not hasattr(mujoco.MjModel, "_address") or not hasattr(mujoco.MjData, "_address"):
        return False
    for path in sorted(Path(mujoco.__file__).parent.glob("libmujoco.so*")):
        try:
            lib = ctypes.CDLL(str(path))
            address = ctypes.cast(lib.mj_step, ctypes.c_void_p).value
        except (OSError, AttributeError):
            continue
        if address:
            llvm.add_symbol(SYMBOL, address)
            return True
    return False


AVAILABLE = _register()
"""Whether kernels may call `mj_step` in this process."""
