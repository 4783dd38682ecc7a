"""Vectors of affine expressions in one variable vector x, as coordinate (triplet) arrays.

A tiny stand-in for cvxpy's expressions, just enough to write the conic problem vectorised
and readable: entry i is sum of val[e] x[col[e]] over the triplets e with row[e] == i, plus
const[i] (repeated (row, col) pairs add up). Rows combine elementwise (+, -, * by a scalar or
a vector of row weights), are selected by a slice or an index array, and are mapped by a
sparse matrix on the left (`D @ beta`). Every operation is a few numpy calls on the triplets,
so a problem of a thousand grid points builds in milliseconds. Nothing is solved here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class Affine:
    """rows = A x + const with A given by its triplets (row, col, val); x the whole vector."""

    row: np.ndarray
    col: np.ndarray
    val: np.ndarray
    const: np.ndarray

    __array_ufunc__ = None  # numpy defers to the reflected operators below

    @staticmethod
    def variable(offset: int, size: int) -> Affine:
        """The block x[offset : offset + size] itself."""
        k = np.arange(size)
        return Affine(k, offset + k, np.ones(size), np.zeros(size))

    @staticmethod
    def constant(value: ArrayLike) -> Affine:
        empty = np.zeros(0, dtype=int)
        return Affine(empty, empty, np.zeros(0), np.array(value, dtype=float).ravel())

    @property
    def rows(self) -> int:
        return self.const.size

    def _lift(self, other: Affine | ArrayLike) -> Affine:
        if isinstance(other, Affine):
            return other
        return Affine.constant(np.broadcast_to(np.asarray(other, dtype=float), self.const.shape))

    def __add__(self, other: Affine | ArrayLike) -> Affine:
        other = self._lift(other)
        return Affine(np.concatenate([self.row, other.row]),
                      np.concatenate([self.col, other.col]),
                      np.concatenate([self.val, other.val]), self.const + other.const)

    __radd__ = __add__

    def __neg__(self) -> Affine:
        return Affine(self.row, self.col, -self.val, -self.const)

    def __sub__(self, other: Affine | ArrayLike) -> Affine:
        return self + (-self._lift(other))

    def __rsub__(self, other: Affine | ArrayLike) -> Affine:
        return self._lift(other) + (-self)

    def __mul__(self, weight: ArrayLike) -> Affine:
        """Elementwise: a scalar, or one weight per row."""
        w = np.asarray(weight, dtype=float)
        if w.ndim == 0:
            return Affine(self.row, self.col, self.val * w, self.const * w)
        w = np.broadcast_to(w, self.const.shape)
        return Affine(self.row, self.col, self.val * w[self.row], self.const * w)

    __rmul__ = __mul__

    def __truediv__(self, weight: ArrayLike) -> Affine:
        return self * (1.0 / np.asarray(weight, dtype=float))

    def __getitem__(self, index: slice | ArrayLike) -> Affine:
        """Rows by a slice or by an index array (entries may repeat)."""
        if isinstance(index, slice):
            start, stop, step = index.indices(self.rows)
            if step == 1:
                keep = (self.row >= start) & (self.row < stop)
                return Affine(self.row[keep] - start, self.col[keep], self.val[keep],
                              self.const[start:stop])
            index = np.arange(start, stop, step)
        index = np.asarray(index, dtype=int)
        pick = sp.csr_matrix((np.ones(index.size), (np.arange(index.size), index)),
                             shape=(index.size, self.rows))
        return pick @ self

    def __rmatmul__(self, matrix: sp.spmatrix | sp.sparray | np.ndarray) -> Affine:
        """matrix @ self: rows mapped by a (sparse or dense) matrix."""
        matrix = sp.csr_matrix(matrix)
        product = (matrix @ self.matrix(int(self.col.max(initial=-1)) + 1)).tocoo()
        return Affine(product.row, product.col, product.data, matrix @ self.const)

    def diff(self) -> Affine:
        """Consecutive differences, rows i+1 - i."""
        return self[1:] - self[:-1]

    def dot(self, weights: ArrayLike) -> Affine:
        """The weighted sum of the rows, one row."""
        w = np.asarray(weights, dtype=float)
        return Affine(np.zeros_like(self.row), self.col, self.val * w[self.row],
                      np.array([w @ self.const]))

    def total(self) -> Affine:
        return self.dot(np.ones(self.rows))

    def compact(self) -> Affine:
        """The same rows with each (row, col) pair stored once."""
        merged = self.matrix(int(self.col.max(initial=-1)) + 1).tocoo()
        return Affine(merged.row, merged.col, merged.data, self.const)

    def value(self, x: np.ndarray) -> np.ndarray:
        """The rows at x."""
        return np.bincount(self.row, weights=self.val * x[self.col],
                           minlength=self.rows) + self.const

    def matrix(self, width: int) -> sp.csr_matrix:
        """The coefficients as a (rows, width) matrix."""
        return sp.csr_matrix((self.val, (self.row, self.col)), shape=(self.rows, width))

