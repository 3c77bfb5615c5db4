"""Named blocks packed into one flat vector: the controller's inputs, state, parameters and the
context passed between stages all use it, so Python, the generated C and the FMU agree on
every offset. Matrices are packed column-major (casadi's and the generated C's order)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class Block:
    name: str
    shape: tuple[int, int]
    unit: str = ""
    doc: str = ""

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]


class Layout:
    """An ordered set of blocks; `offset(name)` and `size` give the C array layout."""

    def __init__(self, name: str, blocks: list[Block]):
        self.name = name
        self.blocks = list(blocks)
        names = [b.name for b in self.blocks]
        if len(set(names)) != len(names):
            raise ValueError(f"layout {name}: duplicate block names")
        self._offset = {}
        k = 0
        for b in self.blocks:
            self._offset[b.name] = k
            k += b.size
        self.size = k

    def __contains__(self, name: str) -> bool:
        return name in self._offset

    def block(self, name: str) -> Block:
        return self.blocks[[b.name for b in self.blocks].index(name)]

    def offset(self, name: str) -> int:
        return self._offset[name]

    def sym(self) -> ca.SX:
        return ca.SX.sym(self.name, self.size)

    def unpack(self, v) -> dict:
        """Vector (SX or numpy) -> {name: matrix of the block's shape}."""
        out = {}
        for b in self.blocks:
            k = self._offset[b.name]
            chunk = v[k : k + b.size]
            if isinstance(v, np.ndarray):
                out[b.name] = chunk.reshape(b.shape, order="F") if b.shape[1] > 1 else chunk.copy()
            else:
                out[b.name] = ca.reshape(chunk, b.shape[0], b.shape[1])
        return out

    def pack(self, values: dict) -> ca.SX:
        """{name: SX or number} -> SX vector; every block must be given."""
        missing = [b.name for b in self.blocks if b.name not in values]
        if missing:
            raise KeyError(f"layout {self.name}: no value for {missing}")
        extra = set(values) - {b.name for b in self.blocks}
        if extra:
            raise KeyError(f"layout {self.name}: unknown blocks {sorted(extra)}")
        parts = []
        for b in self.blocks:
            x = ca.SX(values[b.name])
            if x.shape != b.shape:
                if x.numel() == b.size and 1 in x.shape:
                    x = ca.reshape(x, b.shape[0], b.shape[1])
                else:
                    raise ValueError(f"layout {self.name}: block {b.name} has shape {x.shape}, expected {b.shape}")
            parts.append(ca.vec(x))
        return ca.vertcat(*parts)

    def pack_numeric(self, values: dict) -> np.ndarray:
        out = np.zeros(self.size)
        for b in self.blocks:
            k = self._offset[b.name]
            out[k : k + b.size] = np.asarray(values[b.name], dtype=float).reshape(-1, order="F")
        return out
