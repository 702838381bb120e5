"""The whole-body QP's state between ticks, kept by value and put back in place.

The whole-body QP cannot be deep-copied: its levels write into views of shared buffers, which
a copy would cut apart, and compiled solvers cannot be copied at all. What the next tick
depends on is kept instead by value: every array's values, every object's attributes, every
list's and dict's items reachable from the QP (its warm starts, working sets, per-shape
problems). `restore_in_place` writes them back into the same objects, so every view stays a
view of the buffer it shares. A compiled solver (OSQP) is kept by the Python-side state of its
wrapper only; its own iterate is set by the wrapper's explicit warm start before every solve
that has one (`demo.rewind.checkpoints` says what that leaves).
"""

from __future__ import annotations

import types
from collections import deque
from dataclasses import dataclass

import numpy as np

COMPILED_PACKAGES = ("osqp", "daqp", "proxsuite", "pinocchio", "mujoco", "scipy", "numba")


@dataclass(frozen=True, eq=False)
class KeptState:
    """The values of one object graph: (object, its kept contents) in the order found."""

    entries: tuple[tuple[object, object], ...]

    def nbytes(self) -> int:
        """The kept arrays' bytes (what one kept state costs, its Python objects aside)."""
        return sum(v.nbytes for _, v in self.entries if isinstance(v, np.ndarray))


def _compiled(obj) -> bool:
    return type(obj).__module__.split(".")[0] in COMPILED_PACKAGES


def keep_state(root, shared: set[int] = frozenset()) -> KeptState:
    """The values of everything reachable from `root` but the objects in `shared` (by id),
    modules, classes and compiled objects."""
    entries: list[tuple[object, object]] = []
    seen, stack = set(shared), [root]
    while stack:
        obj = stack.pop()
        if id(obj) in seen or obj is None or isinstance(obj, (str, bytes, int, float, bool)):
            continue
        seen.add(id(obj))
        if isinstance(obj, (types.ModuleType, type)) or _compiled(obj):
            continue
        if isinstance(obj, np.ndarray):
            if obj.dtype != object:
                entries.append((obj, obj.copy()))
        elif isinstance(obj, dict):
            entries.append((obj, dict(obj)))
            stack.extend(obj.values())
        elif isinstance(obj, (list, deque)):
            entries.append((obj, list(obj)))
            stack.extend(obj)
        elif isinstance(obj, (tuple, set, frozenset)):
            stack.extend(obj)  # immutable (a set's members are restored, the set is not used)
        else:
            values = _attributes(obj)
            if values is not None:
                entries.append((obj, values))
                stack.extend(values.values())
    return KeptState(tuple(entries))


def _attributes(obj) -> dict[str, object] | None:
    """`obj`'s attributes (its `__dict__` and its slots), or None for an object without."""
    values: dict[str, object] = dict(vars(obj)) if hasattr(obj, "__dict__") else {}
    for cls in type(obj).__mro__:
        for name in getattr(cls, "__slots__", ()):
            if name != "__dict__" and name != "__weakref__" and hasattr(obj, name):
                values[name] = getattr(obj, name)
    return values if values or hasattr(obj, "__dict__") else None


def restore_in_place(kept: KeptState) -> None:
    """Write `kept` back into the objects it was taken from (the state stays usable)."""
    for obj, value in kept.entries:
        if isinstance(obj, np.ndarray):
            if obj.flags.writeable:
                np.copyto(obj, value)
        elif isinstance(obj, dict):
            obj.clear()
            obj.update(value)
        elif isinstance(obj, deque):
            obj.clear()
            obj.extend(value)
        elif isinstance(obj, list):
            obj[:] = value
        else:
            if hasattr(obj, "__dict__"):
                vars(obj).clear()
            for name, v in value.items():
                object.__setattr__(obj, name, v)
