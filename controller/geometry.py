"""Slider-crank geometry of the controller's model (paper Table 1, IVC from Table 2).

The one place the controller (and its calibration) computes a cylinder volume or the IVC -> SOI volume
ratio of the polytropic compression inside Eq. (35). This module imports neither ``emulator`` nor any
CAN library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["PAPER_GEOMETRY", "EngineGeometry", "cylinder_volume_m3", "volume_ratio"]


@dataclass(frozen=True)
class EngineGeometry:
    """Slider-crank geometry of one cylinder (paper Table 1, valve timing Table 2).

    Parameters
    ----------
    bore_m, stroke_m, conrod_m : float
        Bore, stroke and connecting-rod length in m.
    compression_ratio : float
        Geometric compression ratio r_c (-).
    ivc_cad : float
        Intake valve closing in CAD aTDC (firing).
    """

    bore_m: float = 0.126
    stroke_m: float = 0.166
    conrod_m: float = 0.251
    compression_ratio: float = 17.0
    ivc_cad: float = -148.5

    @property
    def displaced_volume_m3(self) -> float:
        """Displaced volume V_d = pi B^2 S / 4 in m^3 (2.0699 L for the Maxxforce 13)."""
        return math.pi * self.bore_m**2 / 4.0 * self.stroke_m

    @property
    def clearance_volume_m3(self) -> float:
        """Clearance volume V_c = V_d / (r_c - 1) in m^3 (0.1294 L)."""
        return self.displaced_volume_m3 / (self.compression_ratio - 1.0)


#: Navistar Maxxforce 13 geometry used by the paper.
PAPER_GEOMETRY = EngineGeometry()


def cylinder_volume_m3(theta_cad: float, geometry: EngineGeometry = PAPER_GEOMETRY) -> float:
    """Cylinder volume from the slider-crank relation.

    ``V = V_c + (pi B^2/4) (l + a - a cos(theta) - sqrt(l^2 - a^2 sin^2(theta)))``, ``a = S/2``.

    Parameters
    ----------
    theta_cad : float
        Crank angle in CAD aTDC (0 = TDC, V = V_c; +-180 = BDC).
    geometry : EngineGeometry
        Cylinder geometry.

    Returns
    -------
    float
        Volume in m^3 (V_IVC at -148.5 CAD = 2.094e-3 m^3).
    """
    a = geometry.stroke_m / 2.0
    lrod = geometry.conrod_m
    th = math.radians(theta_cad)
    s = lrod + a - a * math.cos(th) - math.sqrt(lrod * lrod - (a * math.sin(th)) ** 2)
    return geometry.clearance_volume_m3 + math.pi * geometry.bore_m**2 / 4.0 * s


def volume_ratio(soi_cad: float, geometry: EngineGeometry = PAPER_GEOMETRY) -> float:
    """Volume ratio ``V_IVC / V_SOI`` of the polytropic compression IVC -> SOI (inside Eq. (35)).

    Parameters
    ----------
    soi_cad : float
        Crank angle of SOI in CAD aTDC.
    geometry : EngineGeometry
        Gives V_IVC (at ``geometry.ivc_cad``) and V_SOI.

    Returns
    -------
    float
        V_IVC / V_SOI (-), about 15.6 at SOI = -5 CAD aTDC.
    """
    return cylinder_volume_m3(geometry.ivc_cad, geometry) / cylinder_volume_m3(soi_cad, geometry)
