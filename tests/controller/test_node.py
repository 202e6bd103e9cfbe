"""ControllerNode fed synthetic frames (built with the codec) on an in-memory bus: fallbacks.

The stream imitates the engine: per firing slot (120 CAD) EEC1 and AIRPATH, every three slots
IC1, AT1IG1, EGF1, LFE1, every cycle BENCH_CMD, then the slot's COMBUSTION frame.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import can
import pytest

from controller.config import DEFAULT_FIRING_ORDER as FIRING_ORDER
from controller.model import load_model
from controller.node import AFR_STOICH, DIESEL_DENSITY_KG_L, ControllerNode
from controller.supervisor import ControllerConfig, Fault, LawName, Mode
from dbc import Codec

SPEED_RPM = 1200.0
SLOT_S = 20.0 / SPEED_RPM  # 120 CAD at 1200 rpm


class MemoryBus:
    """Records sent frames; nothing to receive (frames are handed to ``on_frame`` directly)."""

    def __init__(self) -> None:
        self.sent: list[can.Message] = []
        self.send_errors = self.recv_errors = self.reopens = 0
        self.last_error = ""

    def send(self, msg: can.Message) -> bool:
        self.sent.append(msg)
        return True

    def recv(self, timeout: float | None = None) -> can.Message | None:
        return None


def engine_stream(
    codec: Codec,
    cycles: int,
    *,
    keep: Callable[[str, int, int], bool] = lambda name, cylinder, cycle: True,
    corrupt: Callable[[str, int, int], bool] = lambda name, cylinder, cycle: False,
    fuel_l_h: float = 20.0,
    air_kg_h: float = 500.0,
) -> Iterator[can.Message]:
    """Frames of ``cycles`` engine cycles; ``keep``/``corrupt`` see (name, cylinder, cycle) of the slot."""
    for slot in range(6 * cycles):
        cylinder, cycle = FIRING_ORDER[slot % 6], slot // 6 + 1
        frames: list[tuple[str, dict[str, float]]] = [
            (
                "EEC1",
                {
                    "EngineTorqueMode": 0,
                    "DriversDemandEngPercentTorque": 20,
                    "ActualEngPercentTorque": 20,
                    "EngineSpeed": SPEED_RPM,
                    "SrcAddrssOfCtrllngDvcFrEngCtrl": 0xF9,
                },
            ),
            (
                "AIRPATH",
                {
                    "IntakeManifoldPressure": 150.0,
                    "IntakeManifoldTemp": 300.0,
                    "IntakeO2Fraction": 0.2,
                    "ExhaustO2Fraction": 0.12,
                    "EquivalenceRatio": 0.7,
                },
            ),
        ]
        if slot % 3 == 0:
            frames += [
                (
                    "IC1",
                    {
                        "EngIntakeManifold1Press": 50.0,
                        "EngIntakeManifold1Temp": 27.0,
                        "EngAirInletPress": 101.0,
                        "EngExhaustGasTemp": 400.0,
                    },
                ),
                ("AT1IG1", {"Aftertreatment1IntakeNOx": 100.0, "Aftrtrtmnt1IntakePercentOxygen": 10.8}),
                ("EGF1", {"EngEGR1MassFlowRate": 150.0, "EngIntakeAirMassFlowRate": air_kg_h}),
                ("LFE1", {"EngFuelRate": fuel_l_h}),
            ]
        if slot % 6 == 0:
            frames.append(
                (
                    "BENCH_CMD",
                    {"RunState": 1, "Phase": 0, "CA50Ref": 8.0, "BoostTarget": 1.5, "EgrTarget": 0.25},
                )
            )
        fired = cycle >= 2
        frames.append(
            (
                "COMBUSTION",
                {
                    "Cylinder": cylinder,
                    "Cycle": cycle,
                    "CA50": 8.0 + 0.1 * cylinder if fired else 455.35,
                    "SOI": -6.0,
                    "CA50Valid": int(fired),
                    "SoiSource": 4 if cycle == 2 else 3,
                },
            )
        )
        for name, values in frames:
            if not keep(name, cylinder, cycle):
                continue
            msg = codec.encode(name, values, timestamp=slot * SLOT_S)
            if corrupt(name, cylinder, cycle):
                data = bytearray(msg.data)
                data[0] ^= 0x5A
                msg = can.Message(arbitration_id=msg.arbitration_id, data=data, timestamp=msg.timestamp)
            yield msg


def make_node(
    law: LawName = LawName.ADAPTIVE, config: ControllerConfig | None = None
) -> tuple[ControllerNode, MemoryBus]:
    bus = MemoryBus()
    codec = Codec()
    return ControllerNode(bus, codec, load_model(), config or ControllerConfig(), law), bus


def feed(node: ControllerNode, frames) -> None:
    for msg in frames:
        node.on_frame(msg)


def sent(node: ControllerNode, bus: MemoryBus, name: str) -> list[dict[str, float]]:
    return [node.codec.decode(m).signals for m in bus.sent if node.codec.name_of(m.arbitration_id) == name]


def by_cylinder_cycle(rows: list[dict[str, float]]) -> dict[tuple[int, int], dict[str, float]]:
    out = {}
    for row in rows:
        key = (int(row["Cylinder"]), int(row["Cycle"]))
        assert key not in out, f"two commands for {key}"
        out[key] = row
    return out


def test_healthy_stream_gives_one_command_per_cylinder_per_cycle_from_cycle_3_in_the_law() -> None:
    node, bus = make_node()
    feed(node, engine_stream(node.codec, 8))
    commands = by_cylinder_cycle(sent(node, bus, "SOI_CMD"))
    assert set(commands) == {(c, k) for c in FIRING_ORDER for k in range(3, 10)}
    assert all(int(row["Mode"]) == Mode.ADAPTIVE for row in commands.values())


def test_a_cylinder_whose_combustion_frames_stop_is_commanded_in_ff_fallback_then_recovers() -> None:
    node, bus = make_node(LawName.ADAPTIVE)
    timeout_cycles = node.config.ca50_timeout_cycles
    silent = range(5, 5 + timeout_cycles + 4)  # cylinder 6's reports of these cycles are lost

    def keep(name: str, cylinder: int, cycle: int) -> bool:
        return not (name == "COMBUSTION" and cylinder == 6 and cycle in silent)

    feed(node, engine_stream(node.codec, silent.stop + 4, keep=keep))
    commands = by_cylinder_cycle(sent(node, bus, "SOI_CMD"))
    for cycle in range(3, silent.stop + 5):
        assert (6, cycle) in commands, f"cylinder 6 not commanded for cycle {cycle}"
    after_timeout = range(silent.start + 1 + timeout_cycles, silent.stop + 1)
    assert all(int(commands[(6, k)]["Mode"]) == Mode.FF_FALLBACK for k in after_timeout)
    assert int(commands[(6, silent.stop + 2)]["Mode"]) == Mode.ADAPTIVE  # frames are back
    others = [row for (c, _), row in commands.items() if c != 6]
    assert all(int(row["Mode"]) == Mode.ADAPTIVE for row in others)


def test_feedforward_law_needs_no_combustion_feedback_so_lost_frames_do_not_change_its_mode() -> None:
    node, bus = make_node(LawName.FEEDFORWARD)
    feed(
        node, engine_stream(node.codec, 14, keep=lambda n, c, k: not (n == "COMBUSTION" and c == 6 and k > 4))
    )
    assert all(int(row["Mode"]) == Mode.FEEDFORWARD for row in sent(node, bus, "SOI_CMD"))


def test_corrupt_combustion_crcs_raise_the_ca50_e2e_fault_bit_in_ctrl_status() -> None:
    node, bus = make_node(LawName.ADAPTIVE)
    feed(node, engine_stream(node.codec, 10, corrupt=lambda n, c, k: n == "COMBUSTION" and c == 3 and k >= 5))
    status = [row for row in sent(node, bus, "CTRL_STATUS") if int(row["Cylinder"]) == 3]
    assert any(int(row["Faults"]) & Fault.CA50_E2E for row in status)
    assert node.stats.e2e_rejected["COMBUSTION.crc"] >= 5
    healthy = [row for row in sent(node, bus, "CTRL_STATUS") if int(row["Cylinder"]) != 3]
    assert not any(int(row["Faults"]) & Fault.CA50_E2E for row in healthy)


def test_when_airpath_and_eec1_stop_every_cylinder_holds_its_soi_with_sensor_stale() -> None:
    node, bus = make_node(LawName.ADAPTIVE)
    stop_cycle = 6

    def keep(name: str, cylinder: int, cycle: int) -> bool:
        return name in ("COMBUSTION", "BENCH_CMD") or cycle < stop_cycle

    stale_after_cycles = node.config.sensor_timeout_s / (6 * SLOT_S)  # 0.5 s = 5 cycles at 1200 rpm
    last = stop_cycle + int(stale_after_cycles) + 4
    feed(node, engine_stream(node.codec, last, keep=keep))
    soi = by_cylinder_cycle(sent(node, bus, "SOI_CMD"))
    status = by_cylinder_cycle_status(sent(node, bus, "CTRL_STATUS"), sent(node, bus, "SOI_CMD"))
    final = [soi[(c, last + 1)] for c in FIRING_ORDER]
    assert all(int(row["Mode"]) == Mode.HOLD for row in final)
    assert all(int(status[(c, last + 1)]["Faults"]) & Fault.SENSOR_STALE for c in FIRING_ORDER)
    for c in FIRING_ORDER:
        assert soi[(c, last + 1)]["SOI"] == pytest.approx(soi[(c, last)]["SOI"], abs=0.011)


def by_cylinder_cycle_status(status: list[dict[str, float]], soi: list[dict[str, float]]) -> dict:
    """CTRL_STATUS has no cycle: it follows its SOI_CMD one to one, so pair them in order."""
    assert len(status) == len(soi)
    return {(int(s["Cylinder"]), int(c["Cycle"])): s for s, c in zip(status, soi, strict=True)}


def test_without_airpath_phi_comes_from_fuel_and_fresh_air_flow() -> None:
    node, bus = make_node(LawName.FEEDFORWARD)
    feed(
        node, engine_stream(node.codec, 4, keep=lambda n, c, k: n != "AIRPATH", fuel_l_h=20.0, air_kg_h=500.0)
    )
    meas, age_s = node.measurements()
    assert meas is not None and age_s <= node.config.sensor_timeout_s
    # 20 L/h * 0.832 kg/L = 16.64 kg/h fuel; * 14.57 (A/F)s = 242.4448; / 500 kg/h air = 0.4848896
    assert meas.phi == pytest.approx(0.4848896, rel=1e-9)
    assert meas.phi == pytest.approx(AFR_STOICH * 20.0 * DIESEL_DENSITY_KG_L / 500.0)
    # boost (SPN 102, gauge) + air inlet pressure (SPN 106); 101 kPa reads 100 at the 2 kPa resolution
    assert meas.p_im_bar == pytest.approx((50.0 + 100.0) / 100.0)
    assert all(int(row["Mode"]) == Mode.FEEDFORWARD for row in sent(node, bus, "SOI_CMD"))


def test_sim_truth_frames_are_counted_as_ignored_and_never_decoded() -> None:
    node, bus = make_node()
    truth_id = node.codec.spec("SIM_TRUTH").frame_id
    node.on_frame(can.Message(arbitration_id=truth_id, data=bytes(8)))
    assert node.stats.ignored["SIM_TRUTH"] == 1 and bus.sent == []


# ------------------------------------------------------------------------------------- firing order


def _firing_order_bits(node: ControllerNode, bus: MemoryBus) -> list[bool]:
    return [bool(int(row["Faults"]) & Fault.FIRING_ORDER) for row in sent(node, bus, "CTRL_STATUS")]


def test_the_configured_firing_order_matching_the_engines_raises_no_fault() -> None:
    node, bus = make_node()
    feed(node, engine_stream(node.codec, 12))
    assert not any(_firing_order_bits(node, bus))
    summary = node.summary(1.0)
    assert summary["firing_order"] == {
        "configured": [1, 5, 3, 6, 2, 4], "mismatch": False, "observed": [1, 5, 3, 6, 2, 4],
    }  # fmt: skip
    assert "FIRING_ORDER" not in summary["fault_bits_raised"]


@pytest.mark.parametrize("configured", [(1, 2, 3, 4, 5, 6), (5, 3, 6, 2, 4, 1), (1, 5, 3, 6, 4, 2)])
def test_a_configured_firing_order_other_than_the_engines_is_detected_within_a_few_cycles(
    configured: tuple[int, ...], caplog: pytest.LogCaptureFixture
) -> None:
    node, bus = make_node(config=ControllerConfig(firing_order=configured))
    feed(node, engine_stream(node.codec, 10))
    bits = _firing_order_bits(node, bus)
    assert bits[-1] and node.summary(1.0)["firing_order"]["mismatch"]
    first_cycle_flagged = bits.index(True) // 6 + 3  # commands start with cycle 3
    assert first_cycle_flagged <= 3 + 4
    assert node.stats.faults["FIRING_ORDER"] >= 1
    assert node.summary(1.0)["fault_bits_raised"]["FIRING_ORDER"] == node.stats.faults["FIRING_ORDER"]
    lines = [r.getMessage() for r in caplog.records if "FIRING_ORDER" in r.getMessage()]
    assert len(lines) == 1 and "1-5-3-6-2-4" in lines[0] and "-".join(map(str, configured)) in lines[0]


@pytest.mark.parametrize("seed", range(5))
def test_lost_combustion_frames_do_not_raise_a_firing_order_fault(seed: int) -> None:
    import random

    rng = random.Random(seed)
    lost = {(c, k) for c in FIRING_ORDER for k in range(1, 40) if rng.random() < 0.4}
    node, bus = make_node()

    def keep(name: str, cylinder: int, cycle: int) -> bool:
        return not (name == "COMBUSTION" and (cylinder, cycle) in lost)

    feed(node, engine_stream(node.codec, 40, keep=keep))
    assert not node.firing_check.mismatch and node.firing_check.descents == 0
    assert not any(_firing_order_bits(node, bus))


def test_a_single_out_of_order_frame_is_not_enough_for_a_firing_order_fault() -> None:
    node, _ = make_node()
    check = node.firing_check
    for cycle in range(1, 10):
        order = list(FIRING_ORDER)
        if cycle == 5:
            order[1], order[2] = order[2], order[1]  # one pair of frames swapped in transit
        for cylinder in order:
            check.observe(cylinder, cycle)
        if cycle == 5:
            assert check.descents == 1
    assert not check.mismatch and check.descents == 0  # three clean cycles cleared the evidence


def test_the_exit_line_names_a_firing_order_mismatch_and_only_then() -> None:
    from controller.__main__ import format_summary

    node, _ = make_node(config=ControllerConfig(firing_order=(1, 2, 3, 4, 5, 6)))
    feed(node, engine_stream(node.codec, 10))
    line = format_summary(node.summary(1.0))
    assert line.startswith("controller: stopped; ")
    assert line.endswith(
        "; FIRING ORDER MISMATCH: COMBUSTION frames arrive in the order 1-5-3-6-2-4, "
        "but the configured firing_order is 1-2-3-4-5-6"
    )
    node, _ = make_node()
    feed(node, engine_stream(node.codec, 10))
    assert "FIRING" not in format_summary(node.summary(1.0))


def test_exhaust_pressure_and_temperature_reach_the_measurements_only_while_ei_and_ic1_are_fresh() -> None:
    node, _ = make_node(LawName.HYBRID)
    feed(node, engine_stream(node.codec, 3))
    meas, _ = node.measurements()
    assert meas is not None and meas.p_em_bar is None and meas.t_em_K is None  # no EI yet
    ei = node.codec.encode("EI", {"EngExhaustGasPress": 150.0})
    node.on_frame(ei)
    meas, _ = node.measurements()
    assert meas is not None
    # SPN 1209 is gauge: + SPN 106 (101 kPa reads 100 at its 2 kPa resolution); SPN 173 in degC
    assert meas.p_em_bar == pytest.approx((150.0 + 100.0) / 100.0)
    assert meas.t_em_K == pytest.approx(400.0 + 273.15)
    feed(node, engine_stream(node.codec, 12, keep=lambda n, c, k: n != "EI"))  # EI stops: 12 cycles, 1.2 s
    meas, age_s = node.measurements()
    assert meas is not None and meas.p_em_bar is None and age_s <= node.config.sensor_timeout_s
