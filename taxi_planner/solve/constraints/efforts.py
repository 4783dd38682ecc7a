"""The efforts family of eq. (33): the effort map, eqs. (23)-(25), and the bounds on the
efforts and speeds: the speed limits (34), the torque bound (11), the nose-gear bound and
the trust region of a free sideslip."""

from __future__ import annotations

import numpy as np

from ...model.vehicle import EffortMap
from ..affine import Affine
from ..problem import BETA_MAX, Request
from .formulation import EffortRows, Formulation, Scales, Variables


def effort(effort_map: EffortMap, v: Variables, col: int, b_at: Affine | None = None) -> Affine:
    """Effort `col` (0: T_l, 1: T_r in N m, 2: F_yf in N) per interval through the effort map,
    at the interval's acceleration and at b_at (default: its midpoint's b)."""
    b_at = v.b_mid if b_at is None else b_at
    out = effort_map.A[:, col] * v.a + effort_map.B[:, col] * b_at + effort_map.C[:, col]
    if v.sideslip is not None:
        slip = v.sideslip
        d_beta, d_dbeta, d_ddbeta = sideslip_coefficients(effort_map)
        out = (out + d_beta[:, col] * slip.mid + d_dbeta[:, col] * slip.rate
               + d_ddbeta[:, col] * slip.second)
    return out


def sideslip_coefficients(effort_map: EffortMap) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The effort map's slopes in beta, beta' and beta'' (a free sideslip's)."""
    d_beta, d_dbeta, d_ddbeta = effort_map.D_beta, effort_map.D_dbeta, effort_map.D_ddbeta
    if d_beta is None or d_dbeta is None or d_ddbeta is None:
        raise ValueError("a free sideslip's effort map needs D_beta, D_dbeta and D_ddbeta")
    return d_beta, d_dbeta, d_ddbeta


def effort_rows(request: Request, v: Variables, scale: Scales) -> EffortRows:
    """The efforts per interval, each by its bound (EffortRows)."""
    # eqs. (23)-(25) through the effort map at the interval midpoints, scaled by the bounds
    tl, tr, f = (effort(request.effort, v, col).compact() / bound
                 for col, bound in enumerate((scale.t_ref, scale.t_ref, scale.f_ref)))
    return EffortRows(torque_l=tl, torque_r=tr, nose=f)


def add(f: Formulation) -> None:
    """The rows of eqs. (34) and (11), the nose-gear bound and the sideslip's trust region."""
    grid, cones, v, e = f.request.grid, f.cones, f.v, f.efforts
    t_ref, f_ref = f.scales.t_ref, f.scales.f_ref
    # eq. (34) speed limits
    cones.nonneg(grid.speed_limit**2 / f.scales.b_ref - v.bt)
    # eq. (11) torque bounds (elastic: plus slack), left out where a power cap implies them
    # (solve.constraints.power)
    for effort_row, (c0, _) in zip((e.torque_l, e.torque_r), f.caps):
        cones.abs_le_where(effort_row, 1 + v.sigma, np.minimum(c0[:-1], c0[1:]) >= t_ref)
    # the nose-gear bound. The force is held over the interval at its midpoint state (eqs.
    # 23-25). With a prescribed sideslip (the paper's zero) the force the interval's
    # curvature needs is exactly affine in b (v^2), so the bound at both ends' b holds it at
    # every speed the interval passes through, as the power limit is below; at the midpoint
    # alone an interval could be entered faster than its curvature allows. Both ends also
    # make every row monotone in speed, which reach.py needs. With the free sideslip that
    # slope in b is the linearisation's, and the bound stays on the held (midpoint) force,
    # where the sequential loop checks eqs. (23)-(25) with the exact model.
    for end in ((v.b_mid,) if v.sideslip is not None else (v.b[:-1], v.b[1:])):
        cones.abs_le(effort(f.request.effort, v, 2, end).compact() / f_ref, 1 + v.sigma)
    if v.sideslip is not None:
        # |beta| <= BETA_MAX and |beta - beta_hat| <= beta_trust, as one interval
        beta, beta_hat, trust = v.sideslip.beta, f.request.beta_hat, f.request.beta_trust
        if beta_hat is None:
            raise ValueError("a free sideslip needs its linearisation point beta_hat")
        cones.nonneg(beta - np.maximum(beta_hat - trust, -BETA_MAX),
                     np.minimum(beta_hat + trust, BETA_MAX) - beta)
