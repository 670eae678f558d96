"""An episode's arrays in one float64 buffer: what the compiled step reads and moves.

The compiled step is reached from C (MuJoCo's control callback) through one address, so
everything it needs lives in one buffer of named blocks: the controller's constants and
adaptive state, the plant's constants and state, and work arrays. :data:`BLOCKS` fixes
their order and dimensions; :func:`unpack` gives the compiled code its views, and
:class:`Blob` gives Python the same views by name.
"""

from __future__ import annotations

from typing import Any, Final

import numpy as np

from hfpc.control.command import Array, Ints
from hfpc.jit import jit, jit_inline

BLOCKS: Final = (
    ("g", 1), ("ref", 1), ("arm", 1), ("true_arm", 1), ("rbf", 2), ("info", 1), ("S", 1), ("W", 2), ("Z", 1),
    ("Zs", 1), ("wk", 2), ("M", 2), ("C", 2), ("G", 1), ("x", 1), ("H", 2), ("dH", 2), ("Hp", 2), ("dHp", 2),
    ("Hm", 2), ("T", 1), ("y", 1), ("P", 1), ("PS", 1), ("scratch", 1), ("q", 1), ("dq", 1),
)
"""(name, ndim) of each block, in buffer order."""

LAYOUT_WIDTH: Final = 4
"""Entries per block in the layout: offset, rows, columns (1 for a vector), ndim."""


class Blob:
    """The blocks of one episode: ``arrays`` maps every name of BLOCKS to its initial array
    (copied in). ``data`` is the buffer, ``layout`` the (len(BLOCKS), 4) int64 table."""

    def __init__(self, arrays: dict[str, Array]) -> None:
        shapes = []
        for name, ndim in BLOCKS:
            a = np.asarray(arrays[name], dtype=np.float64)
            if a.ndim != ndim:
                raise ValueError(f"block {name} must have {ndim} dimensions, got shape {a.shape}")
            shapes.append(a.shape if ndim == 2 else (a.shape[0], 1))
        sizes = [r * c for r, c in shapes]
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.data = np.zeros(int(offsets[-1]) + 1)
        self.layout = np.array([(offsets[i], r, c, nd) for i, ((r, c), (_n, nd)) in
                                enumerate(zip(shapes, BLOCKS, strict=True))], dtype=np.int64)
        for name, _nd in BLOCKS:
            self[name][...] = arrays[name]

    def __getitem__(self, name: str) -> Array:
        i = [b for b, _nd in BLOCKS].index(name)
        o, r, c, nd = self.layout[i].tolist()
        v = self.data[o:o + r * c]
        return v.reshape(r, c) if nd == 2 else v


@jit_inline
def _v(data: Array, lay: Ints, i: int) -> Array:
    return data[lay[i, 0]:lay[i, 0] + lay[i, 1]]


@jit_inline
def _m(data: Array, lay: Ints, i: int) -> Array:
    o, r, c = lay[i, 0], lay[i, 1], lay[i, 2]
    return data[o:o + r * c].reshape((r, c))


@jit
def unpack(data: Array, lay: Ints) -> tuple[Any, ...]:
    """The blocks as views, in BLOCKS order (vectors 1-D, matrices 2-D), the arm's work
    matrices M ... y gathered in one tuple."""
    return (_v(data, lay, 0), _v(data, lay, 1), _v(data, lay, 2), _v(data, lay, 3), _m(data, lay, 4),
            _v(data, lay, 5), _v(data, lay, 6), _m(data, lay, 7), _v(data, lay, 8), _v(data, lay, 9),
            _m(data, lay, 10),
            (_m(data, lay, 11), _m(data, lay, 12), _v(data, lay, 13), _v(data, lay, 14), _m(data, lay, 15),
             _m(data, lay, 16), _m(data, lay, 17), _m(data, lay, 18), _m(data, lay, 19), _v(data, lay, 20),
             _v(data, lay, 21)),
            _v(data, lay, 22), _v(data, lay, 23), _v(data, lay, 24), _v(data, lay, 25), _v(data, lay, 26))
