"""Conic data in the form every conic solver takes, and the builder that collects its rows.

    min q^T x  s.t.  A x + s = b,  s in K = R+^n_nonneg x SOC(k_1) x SOC(k_2) ...

Nothing here knows eq. (33): the constraint families (solve.constraints) write its rows as
Affine expressions (solve.affine) into a ConeBuilder, whose problem() is the ConicProblem.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .affine import Affine


@dataclass(frozen=True)
class ConicProblem:
    """min q^T x  s.t.  A x + s = b,  s in K = R+^n_nonneg x SOC(soc_dims[0]) x SOC(...) ...

    q: (n_var,) objective; A: (n_rows, n_var) scipy.sparse csc; b: (n_rows,).
    Rows in cone order: the first n_nonneg rows are nonnegative (s >= 0), then each
    second-order cone's rows contiguous, soc_dims[k] of them, the first its "t":
    s = (t, u), ||u|| <= t. There are no equality rows.
    layout: variable family -> its slice of x (unpack); every family is scaled to order 1.
    """

    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    n_nonneg: int
    soc_dims: tuple[int, ...]
    layout: dict[str, slice]

    def unpack(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """x split into its variable families."""
        return {name: x[where] for name, where in self.layout.items()}


class ConeBuilder:
    """Variables (in layout order) and cone rows, each row an Affine expression."""

    def __init__(self) -> None:
        self.layout: dict[str, slice] = {}
        self.width = 0
        self.nonneg_rows: list[Affine] = []
        self.socs: list[tuple[Affine, ...]] = []

    def variable(self, name: str, size: int, nonneg: bool = False) -> Affine:
        """A new block of `size` variables named `name` (>= 0 if nonneg)."""
        self.layout[name] = slice(self.width, self.width + size)
        x = Affine.variable(self.width, size)
        self.width += size
        if nonneg:
            self.nonneg(x)
        return x

    def nonneg(self, *rows: Affine) -> None:
        """rows >= 0 elementwise."""
        self.nonneg_rows.extend(rows)

    def abs_le(self, x: Affine, bound: Affine | float) -> None:
        """|x| <= bound elementwise."""
        self.nonneg(bound - x, bound + x)

    def abs_le_where(self, x: Affine, bound: Affine | float, rows: np.ndarray) -> None:
        """|x| <= bound on the rows where `rows` is true (bound a number, or an Affine of x's
        rows)."""
        at = np.flatnonzero(rows)
        if at.size:
            self.abs_le(x[at], bound[at] if isinstance(bound, Affine) else bound)

    def rotated_soc(self, x: Affine, y: Affine, z: Affine) -> None:
        """z^2 <= x y with x, y >= 0, elementwise, as ||(2 z, x - y)|| <= x + y."""
        self.socs.append((x + y, 2 * z, x - y))

    def problem(self, objective: Affine) -> ConicProblem:
        """The cone rows in order (nonnegative, then each cone's rows contiguous) as
        A x + s = b: s = G x + h in K is A = -G, b = h. One concatenation of the triplets."""
        parts, rows, consts, soc_dims = [], [], [], []
        start = 0
        for part in self.nonneg_rows:
            parts.append(part)
            rows.append(part.row + start)
            consts.append(part.const)
            start += part.rows
        n_nonneg = start
        for cone in self.socs:  # cone k's rows (t_k, u1_k, u2_k), one cone per row k
            dim, count = len(cone), cone[0].rows
            for j, part in enumerate(cone):
                parts.append(part)
                rows.append(part.row * dim + (start + j))
            consts.append(np.column_stack([part.const for part in cone]).ravel())
            soc_dims += [dim] * count
            start += dim * count
        a_matrix = sp.csc_matrix(
            (-np.concatenate([p.val for p in parts]),
             (np.concatenate(rows), np.concatenate([p.col for p in parts]))),
            shape=(start, self.width))
        return ConicProblem(q=objective.matrix(self.width).toarray().ravel(), A=a_matrix,
                            b=np.concatenate(consts), n_nonneg=n_nonneg,
                            soc_dims=tuple(soc_dims), layout=dict(self.layout))
