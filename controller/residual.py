"""Dynamic residual-gas fraction from signals the engine sends (the paper's future work after Case 4).

The paper keeps X_r at its mean 0.0642 in the third term of Eq. (35) and names a dynamic residual
estimate as future work (Case 4: X_r falls from 0.0721 to 0.0415 as EGR goes to 50 %). This module
estimates it per cylinder and cycle from the ideal-gas masses at the two valve events, Eq. (8)::

    m_r     = p_em V_EVC / (R T_r),          T_r = theta_r T_em
    m_IVC   = P_IVC V_IVC / (R T_IVC)        (Eqs. (3), (4) of the controller's own model)
    X_r     = m_r / (m_IVC - m_r)            (Eq. (8): residual over air + fuel + EGR)

- p_em: exhaust manifold pressure, absolute (J1939 SPN 1209 Engine Exhaust Pressure 1, gauge, plus
  SPN 106 air inlet pressure); during the exhaust stroke the cylinder pressure follows the manifold.
- T_em: exhaust gas temperature (SPN 173); the residual left in the cylinder at EVC is hotter than
  the mass-mean manifold gas, which has lost heat to the runner and manifold walls: ``theta_r`` is that
  ratio (default 1.2, an estimate; with it the estimate stays within about 15 % of the plant's true X_r
  at the paper's operating points, see ``tests/controller/test_residual.py``).
- V_EVC: cylinder volume at exhaust valve closing (paper Table 1: 389 CAD aTDC firing = 29 CAD after
  the gas-exchange TDC), V_IVC at intake valve closing, both from :mod:`controller.geometry`.
- The gas constant cancels (exhaust and charge are taken with the same R).

The estimate neglects the valve-overlap backflow and the pulse in the exhaust branch; both move X_r
by a few thousandths, i.e. a few hundredths of a CAD through Eq. (16) with the calibrated c16.
"""

from __future__ import annotations

import math

from .geometry import PAPER_GEOMETRY, EngineGeometry, cylinder_volume_m3

__all__ = ["EVC_CAD", "RESIDUAL_TEMPERATURE_RATIO", "X_R_RANGE", "residual_fraction"]

#: Exhaust valve closing, CAD after the gas-exchange TDC (paper Table 1: 389 CAD aTDC firing).
EVC_CAD: float = 29.0
#: Residual gas temperature at EVC over the exhaust manifold temperature, T_r / T_em (-), estimate.
RESIDUAL_TEMPERATURE_RATIO: float = 1.2
#: Range the estimate is held in: the paper's X_r over all its GT-ISE simulations (0.0344-0.0909, text
#: after Eq. (35)). Outside it the signals are not those of a fired, warm engine: at start-up IC1
#: still carries the cold exhaust temperature (one frame per 500 ms), which alone would read X_r 0.15.
X_R_RANGE: tuple[float, float] = (0.0344, 0.0909)


def residual_fraction(
    *,
    p_em_bar: float,
    t_em_K: float,
    p_ivc_bar: float,
    t_ivc_K: float,
    geometry: EngineGeometry = PAPER_GEOMETRY,
    evc_cad: float = EVC_CAD,
    temperature_ratio: float = RESIDUAL_TEMPERATURE_RATIO,
) -> float:
    """Residual gas fraction X_r (Eq. (8), held in ``X_R_RANGE``) from the ideal-gas masses at EVC and IVC.

    Parameters
    ----------
    p_em_bar : float
        Exhaust manifold pressure, bar absolute.
    t_em_K : float
        Exhaust manifold gas temperature, K.
    p_ivc_bar, t_ivc_K : float
        Cylinder pressure (bar absolute) and temperature (K) at IVC, Eqs. (4) and (3).
    geometry : EngineGeometry
        Gives V_IVC (``geometry.ivc_cad``) and V_EVC.
    evc_cad : float
        Exhaust valve closing, CAD after the gas-exchange TDC.
    temperature_ratio : float
        T_r / T_em (-), > 0.

    Returns
    -------
    float
        X_r (fraction).

    Raises
    ------
    ValueError
        A pressure or temperature is not finite and positive, or the residual mass is not below the
        trapped mass.
    """
    values = {"p_em_bar": p_em_bar, "t_em_K": t_em_K, "p_ivc_bar": p_ivc_bar, "t_ivc_K": t_ivc_K,
              "temperature_ratio": temperature_ratio}  # fmt: skip
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"Expected {name} finite and > 0, but got {value!r}")
    m_r = p_em_bar * cylinder_volume_m3(evc_cad, geometry) / (temperature_ratio * t_em_K)
    m_ivc = p_ivc_bar * cylinder_volume_m3(geometry.ivc_cad, geometry) / t_ivc_K
    if not m_r < m_ivc:
        raise ValueError(f"Expected the residual mass below the trapped mass, but got {m_r:g} >= {m_ivc:g}")
    lo, hi = X_R_RANGE
    return min(max(m_r / (m_ivc - m_r), lo), hi)
