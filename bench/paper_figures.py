"""The paper's reported results as data (Simulation and Analysis section, Tables 7-12).

All angles in CAD (CA50 error = CA50 - reference), times in s. Phase 0 is the first operating
point (0-10 s), phase 1 the second (10-20 s). Case keys are ``"case1"`` .. ``"case4"``; law keys
``"adaptive"``, ``"feedforward"``, ``"pid"``. ``None`` means the paper does not report the figure.
"""

from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class PhaseFigures:
    """What the paper reports for one case, law and operating point.

    :param ss_err: reported steady-state error range over cylinders (min, max), CAD.
    :param ss_err_bound: claimed bound on |steady-state error| when no range is given, CAD.
    :param overshoot: reported overshoot range over cylinders (min, max), CAD.
    :param settle_cycles_max: claimed cycles to reach +-1 CAD (after activation / after the change).
    :param transient_err: reported range of the error (min, max) during the transient after the
        change, CAD: its largest magnitude is the paper's peak error.
    :param peak_err_bound: claimed bound on |error| over the operating point, CAD.
    :param note: the paper's wording.
    """

    ss_err: tuple[float, float] | None = None
    ss_err_bound: float | None = None
    overshoot: tuple[float, float] | None = None
    settle_cycles_max: int | None = None
    transient_err: tuple[float, float] | None = None
    peak_err_bound: float | None = None
    note: str = ""


#: Per case, per law: the figures of phase 0 and phase 1.
PAPER_CASES: dict[str, dict[str, tuple[PhaseFigures, PhaseFigures]]] = {
    "case1": {
        "adaptive": (
            PhaseFigures(
                ss_err=(-0.04, 0.06),
                settle_cycles_max=10,
                note="ss -0.04..0.06 after 5 s; errors < +-1 CAD after 10 cycles (Fig. 8)",
            ),
            PhaseFigures(
                ss_err_bound=0.1, settle_cycles_max=10, note="ss < +-0.1 overall; steady state in 10 cycles"
            ),
        ),
        "feedforward": (
            PhaseFigures(
                ss_err=(0.07, 0.26),
                settle_cycles_max=10,
                peak_err_bound=0.6,
                note="errors < 0.6 CAD before the change; ss 0.07..0.26 (Fig. 9)",
            ),
            PhaseFigures(
                ss_err=(0.08, 0.27), settle_cycles_max=10, note="ss 0.08..0.27 after boost 1.5->2.5 bar"
            ),
        ),
        "pid": (
            PhaseFigures(ss_err_bound=0.1, note="steady state at 7.6 s, ss within +-0.1 (Fig. 10)"),
            PhaseFigures(
                ss_err_bound=0.1, note="tracks 15 cycles after boost reaches steady state; ss within +-0.1"
            ),
        ),
    },
    "case2": {
        "adaptive": (
            PhaseFigures(ss_err=(-0.04, 0.06), settle_cycles_max=10, note="ss -0.04..0.06 (Fig. 13)"),
            PhaseFigures(
                ss_err=(-0.08, 0.09),
                overshoot=(0.6, 1.2),
                settle_cycles_max=10,
                note="ref 8->10 CAD; overshoot 0.6..1.2; ss -0.08..0.09",
            ),
        ),
        "feedforward": (
            PhaseFigures(ss_err=(-0.09, 0.08), settle_cycles_max=10, note="ss -0.09..0.08 (Fig. 14)"),
            PhaseFigures(
                ss_err=(-0.03, 0.13), settle_cycles_max=10, note="no significant overshoot; ss -0.03..0.13"
            ),
        ),
    },
    "case3": {
        "adaptive": (
            PhaseFigures(
                ss_err=(-0.08, 0.03),
                settle_cycles_max=10,
                note="+-1 CAD in 10 cycles; ss -0.08..0.03 (Fig. 15)",
            ),
            PhaseFigures(
                ss_err=(-0.04, 0.08),
                settle_cycles_max=10,
                transient_err=(-0.40, 0.26),
                note="transient errors -0.40..0.26; ss -0.04..0.08",
            ),
        ),
        "feedforward": (
            PhaseFigures(
                ss_err=(-0.14, 0.06),
                settle_cycles_max=10,
                note="+-1 CAD in 10 cycles; ss -0.14..0.06 (Fig. 16)",
            ),
            PhaseFigures(ss_err=(0.21, 0.30), settle_cycles_max=10, note="ss 0.21..0.30"),
        ),
    },
    "case4": {
        "adaptive": (
            PhaseFigures(
                ss_err=(-0.08, 0.08),
                settle_cycles_max=10,
                note="oscillates until cycle 15; ss -0.08..0.08 (Fig. 18)",
            ),
            PhaseFigures(
                ss_err=(-0.10, 0.08),
                overshoot=(0.70, 0.75),
                settle_cycles_max=10,
                note="EGR 0->50 %; overshoot 0.70..0.75; ss -0.10..0.08",
            ),
        ),
        "feedforward": (
            PhaseFigures(ss_err=(0.08, 0.23), settle_cycles_max=10, note="ss 0.08..0.23 (Fig. 19)"),
            PhaseFigures(
                ss_err=(0.94, 1.21),
                settle_cycles_max=10,
                note="ss 0.94..1.21 (fixed residual fraction 0.0642 in the model)",
            ),
        ),
    },
}

#: Where the paper shows each case and law: its figure and its settings table (Simulation and
#: Analysis section; the figures are the text's, e.g. "shown in Fig. 8").
PAPER_SOURCES: dict[str, dict[str, str]] = {
    "case1": {"adaptive": "Fig. 8, Table 7", "feedforward": "Fig. 9, Table 7", "pid": "Fig. 10, Table 7"},
    "case2": {"adaptive": "Fig. 13, Table 8", "feedforward": "Fig. 14, Table 8"},
    "case3": {"adaptive": "Fig. 15, Table 9", "feedforward": "Fig. 16, Table 9"},
    "case4": {"adaptive": "Fig. 18, Table 10", "feedforward": "Fig. 19, Table 10"},
}

#: Operating points of Tables 7-10: (first, second) per quantity.
CASE_SETTINGS: dict[str, dict[str, tuple[float, float]]] = {
    "case1": {
        "speed_rpm": (1200, 1200),
        "charge_temp_k": (300, 300),
        "boost_bar": (1.5, 2.5),
        "phi": (0.7, 0.7),
        "egr_pct": (25, 25),
        "ca50_ref_cad": (8, 8),
    },
    "case2": {
        "speed_rpm": (1200, 1200),
        "charge_temp_k": (300, 300),
        "boost_bar": (2.0, 2.0),
        "phi": (0.7, 0.7),
        "egr_pct": (25, 25),
        "ca50_ref_cad": (8, 10),
    },
    "case3": {
        "speed_rpm": (1200, 1500),
        "charge_temp_k": (300, 300),
        "boost_bar": (2.0, 2.0),
        "phi": (0.5, 0.9),
        "egr_pct": (25, 25),
        "ca50_ref_cad": (8, 8),
    },
    "case4": {
        "speed_rpm": (1200, 1500),
        "charge_temp_k": (300, 300),
        "boost_bar": (2.0, 2.0),
        "phi": (0.5, 0.9),
        "egr_pct": (0, 50),
        "ca50_ref_cad": (8, 8),
    },
}

#: The paper's targets per law: cycles to +-1 CAD after activation and after each change, and the
#: bound on |steady-state error| (CAD). PID has no target (reported only).
#: The hybrid law's targets are this project's goals for it (issue 14), not the paper's: +-1 CAD in
#: <= 5 cycles and +-0.5 CAD in <= 10 after activation and every change, steady state within +-0.1
#: CAD (and, across laws, a peak after each change below the feedforward law's: :data:`PEAK_BELOW`).
TARGETS: dict[str, dict[str, float]] = {
    "adaptive": {"settle_cycles_max": 10, "ss_err_abs_max": 0.1},
    "feedforward": {"settle_cycles_max": 10, "ss_err_abs_max": 1.3},
    "hybrid": {"settle_cycles_max": 5, "settle_cycles_0p5_max": 10, "ss_err_abs_max": 0.1},
}
#: (law, reference law): the law's peak |error| after every change (phases >= 1) must be below the
#: reference law's in the same case.
PEAK_BELOW: tuple[tuple[str, str], ...] = (("hybrid", "feedforward"),)

#: Table 12: whole-run std of the CA50 error per cylinder (CAD), adaptive law, Case 2 first
#: operating point: (without CA50 measurement noise, with 0.5 CAD noise).
TABLE12_ERR_STD: dict[int, tuple[float, float]] = {
    1: (1.4426, 1.4218),
    2: (1.5743, 1.6151),
    3: (1.3372, 1.3720),
    4: (1.5440, 1.5815),
    5: (1.3689, 1.4094),
    6: (1.2909, 1.3248),
}
#: Table 12 measurement noise (CAD).
TABLE12_NOISE_CAD = 0.5

#: Table 11: error response of the CA50 prediction: (source, error value, std, max) in CAD.
TABLE11: tuple[tuple[str, str, float, float], ...] = (
    ("No Error", "-", 0.47, 2.00),
    ("T_im", "+5 K", 0.46, 2.02),
    ("T_im", "-5 K", 0.48, 1.99),
    ("P_im", "+0.1 bar", 0.45, 2.11),
    ("P_im", "-0.1 bar", 0.58, 2.17),
    ("EGR", "+5%", 0.48, 1.99),
    ("EGR", "-5%", 0.47, 2.02),
    ("Equivalence Ratio", "+0.05", 0.47, 2.00),
    ("Equivalence Ratio", "-0.05", 0.48, 2.01),
    ("X_r", "+0.03", 0.47, 1.92),
    ("X_r", "-0.03", 0.47, 2.08),
)


def case_key(scenario: str) -> str | None:
    """``"case1"``..``"case4"`` for a scenario name such as ``"case2"``, ``"Case 2"``, ``"case_2_ref"``."""
    match = re.search(r"case[\s_-]*([1-4])", scenario.lower())
    return f"case{match.group(1)}" if match else None


def law_key(law: str) -> str:
    """Normalised law name: ``"adaptive"``, ``"feedforward"`` (also ``"ff"``), ``"pid"`` or as given."""
    name = law.strip().lower().replace("-", "").replace("_", "")
    return {"ff": "feedforward", "feedforward": "feedforward", "adaptive": "adaptive", "pid": "pid"}.get(
        name, name
    )


def paper_source(scenario: str, law: str) -> str | None:
    """The paper's figure and settings table for a scenario and law (``"Fig. 8, Table 7"``), or ``None``."""
    return PAPER_SOURCES.get(case_key(scenario) or "", {}).get(law_key(law))


def paper_phase(scenario: str, law: str, phase: int) -> PhaseFigures | None:
    """The paper's figures for a scenario, law and phase index, or ``None``."""
    case = case_key(scenario)
    phases = PAPER_CASES.get(case or "", {}).get(law_key(law))
    if phases is None or not 0 <= phase < len(phases):
        return None
    return phases[phase]
