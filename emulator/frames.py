"""Frame builders: plant readings -> DBC signal values (opendbc's ``create_<x>`` style).

Each builder returns the scaled signal dict of one message; the codec does the packing. Values are
clipped into the DBC's range so a sensor reading past a frame's limit saturates as a real sensor
frame does instead of failing the encode.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from enum import IntEnum

from dbc import Codec

from .plant import CombustionResult, Sensors

#: Molar mass ratio exhaust/O2, to turn an O2 mass fraction into the volume percent of SPN 3217.
_O2_MASS_TO_VOLUME = 28.9 / 32.0
#: Maxxforce 13 reference torque for the percent-torque SPNs (about 1700 lb-ft), N m.
REFERENCE_TORQUE_NM = 2300.0
_DISPLACEMENT_M3 = 0.01242
#: Air inlet (ambient) pressure sent as SPN 106, kPa absolute; SPN 1209 is sent relative to it.
_AMBIENT_KPA = 101.1



class SoiSource(IntEnum):
    """Where the applied SOI came from: the DBC's value table of ``COMBUSTION.SoiSource`` (member names
    are its names in UPPER_SNAKE case; a test reads the DBC and checks it)."""

    COMMANDED = 0
    BASE_MAP_TIMEOUT = 1
    HELD_LAST_VALID = 2
    UNFUELLED = 3
    BASE_MAP_STARTUP = 4
    OVERRIDE = 5


#: The members under their short names (the bench and older tests use them).
COMMANDED, BASE_MAP_TIMEOUT, HELD_LAST_VALID, UNFUELLED, BASE_MAP_STARTUP, OVERRIDE = SoiSource


class FrameBuilder:
    """Builds the engine's frames; knows the DBC ranges to clip against."""

    def __init__(self, codec: Codec) -> None:
        self.codec = codec
        self._clip = codec.saturate
        self._cycle_modulo = codec.modulo("COMBUSTION", "Cycle")
        self._cycle_low_modulo = codec.modulo("COMBUSTION_DETAIL", "CycleLow")
        self._no_ca50 = codec.maximum("COMBUSTION", "CA50")
        self._no_truth_ca50 = codec.maximum("SIM_TRUTH", "CA50")
        self._no_truth_soc = codec.maximum("SIM_TRUTH", "SOC")
        self._bench_address = codec.node_addresses["BENCH"]
        self._wrapping = {
            name: tuple((signal, codec.modulo(name, signal)) for signal in signals)
            for name, signals in _WRAPPING.items()
        }

    def cyclic(self, name: str, sensors: Sensors, extra: dict[str, float]) -> dict[str, float]:
        """Signal values of cyclic message ``name`` (``extra`` carries node state, e.g. BENCH_CMD);
        counters wrap at their DBC width."""
        if name == "EEC1":  # the only builder that names the bench (the dynamometer holds the speed)
            extra = {**extra, "bench_address": self._bench_address}
        values = _CYCLIC[name](sensors, extra)
        for signal, modulo in self._wrapping.get(name, ()):
            values[signal] = int(values[signal]) % modulo
        return self._clip(name, values)

    def combustion(self, result: CombustionResult, cycle: int, source: SoiSource) -> dict[str, float]:
        fired = result.ca50_cad is not None
        return self._clip(
            "COMBUSTION",
            {
                "Cylinder": result.cylinder,
                "Cycle": cycle % self._cycle_modulo,
                "CA50": result.ca50_cad if fired else self._no_ca50,
                "SOI": result.soi_cad,
                "CA50Valid": 1 if fired else 0,
                "SoiSource": int(source),
            },
        )

    def detail(self, result: CombustionResult, cycle: int) -> dict[str, float]:
        fired = result.ca50_cad is not None
        return self._clip(
            "COMBUSTION_DETAIL",
            {
                "Cylinder": result.cylinder,
                "SOC": result.soc_cad if fired and result.soc_cad is not None else 0.0,
                "BurnDuration": result.burn_duration_cad if fired and result.burn_duration_cad else 0.0,
                "IMEP": result.imep_bar,
                "PMax": result.p_max_bar,
                "CycleLow": cycle % self._cycle_low_modulo,
            },
        )

    def truth_pages(self, result: CombustionResult) -> tuple[dict[str, float], dict[str, float]]:
        t = result.truth
        page0 = {
            "Page": 0,
            "Cylinder": result.cylinder,
            "EGR": t.egr,
            "ResidualFraction": t.x_r,
            "PIVC": t.p_ivc_bar,
            "TIVC": t.t_ivc_K,
        }
        page1 = {  # physical truth only: the bench forms control-model states in its model's coordinates
            "Page": 1,
            "Cylinder": result.cylinder,
            "SOC": t.soc_cad if t.soc_cad is not None else self._no_truth_soc,
            "CA50": t.ca50_cad if t.ca50_cad is not None else self._no_truth_ca50,
            "EquivalenceRatio": t.phi,
            "EngineSpeed": t.speed_rpm,
        }
        return self._clip("SIM_TRUTH", page0), self._clip("SIM_TRUTH", page1)


def _eec1(s: Sensors, extra: dict[str, float]) -> dict[str, float]:
    torque_nm = extra.get("imep_bar", 0.0) * 1e5 * _DISPLACEMENT_M3 / (4.0 * 3.141592653589793)
    percent = 100.0 * torque_nm / REFERENCE_TORQUE_NM
    return {
        "EngineTorqueMode": 0,
        "DriversDemandEngPercentTorque": percent,
        "ActualEngPercentTorque": percent,
        "EngineSpeed": s.speed_rpm,
        "SrcAddrssOfCtrllngDvcFrEngCtrl": extra["bench_address"],  # the dynamometer holds the speed
    }


def _ic1(s: Sensors, extra: dict[str, float]) -> dict[str, float]:
    return {
        "EngIntakeManifold1Press": max(0.0, s.boost_kpa_gauge),
        "EngIntakeManifold1Temp": s.t_im_K - 273.15,
        "EngAirInletPress": _AMBIENT_KPA,
        "EngExhaustGasTemp": extra.get("t_em_K", 273.15) - 273.15,
    }


def _at1ig1(s: Sensors, extra: dict[str, float]) -> dict[str, float]:
    return {
        "Aftertreatment1IntakeNOx": math.nan,  # no NOx model: J1939 "not available" (raw 0xFFFF)
        "Aftrtrtmnt1IntakePercentOxygen": 100.0 * s.x_o2_em * _O2_MASS_TO_VOLUME,
    }


def _ei(s: Sensors, extra: dict[str, float]) -> dict[str, float]:
    return {"EngExhaustGasPress": s.p_em_sensor_kpa - _AMBIENT_KPA}  # SPN 1209 is gauge


def _egf1(s: Sensors, extra: dict[str, float]) -> dict[str, float]:
    return {"EngEGR1MassFlowRate": s.w_egr_kg_h, "EngIntakeAirMassFlowRate": s.w_air_kg_h}


def _lfe1(s: Sensors, extra: dict[str, float]) -> dict[str, float]:
    return {"EngFuelRate": s.fuel_rate_l_h}


def _airpath(s: Sensors, extra: dict[str, float]) -> dict[str, float]:
    return {
        "IntakeManifoldPressure": s.p_im_kpa,
        "IntakeManifoldTemp": s.t_im_K,
        "IntakeO2Fraction": s.x_o2_im,
        "ExhaustO2Fraction": s.x_o2_em,
        "EquivalenceRatio": s.phi,
    }


def _engine_status(s: Sensors, extra: dict[str, float]) -> dict[str, float]:
    return {
        "EngineCycle": int(extra["cycle"]),
        "BaseMapFallbackMask": int(extra["fallback_mask"]),
        "RejectedCommands": int(extra["rejected"]),
        "MissedCommands": int(extra["missed"]),
        "SimMode": int(extra["sim_mode"]),
        "RunState": int(extra["run_state"]),
    }


def _bench_cmd(s: Sensors, extra: dict[str, float]) -> dict[str, float]:
    return {
        "RunState": int(extra["run_state"]),
        "Phase": int(extra["phase"]) % 256,
        "CA50Ref": extra["ca50_ref"],
        "BoostTarget": extra["boost_bar"],
        "EgrTarget": extra["egr"],
    }


_CYCLIC: dict[str, Callable[[Sensors, dict[str, float]], dict[str, float]]] = {
    "EEC1": _eec1,
    "IC1": _ic1,
    "AT1IG1": _at1ig1,
    "EI": _ei,
    "EGF1": _egf1,
    "LFE1": _lfe1,
    "AIRPATH": _airpath,
    "ENGINE_STATUS": _engine_status,
    "BENCH_CMD": _bench_cmd,
}

#: Counter signals that wrap (modulo their DBC width) instead of saturating.
_WRAPPING = {"ENGINE_STATUS": ("EngineCycle", "RejectedCommands", "MissedCommands")}

#: The cyclic messages the engine process sends (their periods come from the DBC).
CYCLIC_MESSAGES = tuple(_CYCLIC)
