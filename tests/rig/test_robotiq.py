"""The Robotiq driver over both links against the fake written from the manual (loopback)."""

from __future__ import annotations

import io
import re
import time
from pathlib import Path

import pytest
import yaml

from gripforce.errors import GripforceError
from gripforce.rig.base import DeviceError, DeviceTimeout, Gripper
from gripforce.rig.robotiq import (
    FAULTS,
    MAJOR_FAULTS,
    MODELS,
    ForceMap,
    ModbusLink,
    Robotiq,
    RobotiqFault,
    UrcapLink,
    decode_status,
    encode_request,
)
from tests.fakes.robotiq import FakeRobotiqModbus, FakeRobotiqModel, FakeRobotiqUrcap


@pytest.fixture(params=["modbus-rtu", "urcap-socket"])
def rig(request):
    """(driver, model, the link's fake), the driver connected."""
    model = FakeRobotiqModel(part_width_mm=30.0)
    if request.param == "modbus-rtu":
        fake = FakeRobotiqModbus(model)
        link = ModbusLink(host="127.0.0.1", tcp_port=fake.port, timeout_s=0.5)
    else:
        fake = FakeRobotiqUrcap(model)
        link = UrcapLink("127.0.0.1", fake.port, timeout_s=0.5)
    driver = Robotiq(link, motion_timeout_s=2.0, activation_timeout_s=2.0)
    try:
        with driver:
            yield driver, model, fake
    finally:
        fake.close()


def test_the_registers_round_trip_as_the_manual_lays_them_out():
    # the manual's example: activate, go to, closed, full speed and force
    assert encode_request(1, 1, 0, 255, 255, 255) == [0x0900, 0x00FF, 0xFFFF]
    s = decode_status([0xF900, 0x0DFF, 0xE6A0])
    assert (s.gact, s.ggto, s.gsta, s.gobj) == (1, 1, 3, 3)
    assert (s.gflt, s.gpr, s.gpo, s.gcu) == (0x0D, 255, 230, 0xA0)
    with pytest.raises(DeviceError, match="rFR = 300: a register byte is 0..255"):
        encode_request(1, 1, 0, 0, 0, 300)
    with pytest.raises(DeviceError, match="expected three 16-bit values"):
        decode_status([1, 2])


def test_the_force_map_goes_both_ways_and_refuses_what_it_does_not_span():
    default = ForceMap.datasheet(MODELS["2f-85"])
    assert not default.calibrated and "uncalibrated" in default.source
    assert default.to_register(20.0) == 0 and default.to_register(235.0) == 255
    assert default.to_newton(default.to_register(40.0)) == pytest.approx(40.0, abs=0.5)
    measured = ForceMap((0, 100, 255), (25.0, 90.0, 220.0), True, "gauge 2026-12-01")
    assert measured.to_register(90.0) == 100 and measured.to_newton(50) == pytest.approx(57.5)
    with pytest.raises(DeviceError, match=r"grip force 10 N outside the force map's 20..235 N"):
        default.to_register(10.0)
    with pytest.raises(ValueError, match="must both increase"):
        ForceMap((0, 100), (50.0, 40.0), True, "wrong")


def test_every_fault_code_has_its_words():
    assert set(FAULTS) == {0x05, 0x07, 0x08, 0x09, 0x0A, 0x0B, 0x0C, 0x0D, 0x0E, 0x0F}
    assert set(FAULTS) >= MAJOR_FAULTS


def test_recover_activates_then_grip_holds_at_the_parts_width_and_release_opens(rig):
    driver, model, _ = rig
    assert isinstance(driver, Gripper)
    assert driver.state().state == "ERROR"  # not activated yet
    with pytest.raises(DeviceError, match="not activated"):
        driver.grip(40.0, 30.0)
    assert driver.recover() == "not activated: activated"
    assert driver.state().state == "IDLE" and driver.state().width_mm == pytest.approx(85.0)
    held = driver.grip(40.0, 30.0)
    assert held.state == "HOLDING" and held.width_mm == pytest.approx(30.0, abs=0.5) and held.force_n == 40.0
    assert model.log[-1].endswith("force=24")  # 40 N on the datasheet's line: (40 - 20) / 215 * 255 = 23.7
    driver.release()
    s = driver.state()
    assert s.state == "IDLE" and s.width_mm == pytest.approx(40.0, abs=0.5)
    assert driver.recover() is None  # active already: it only homes
    assert driver.state().width_mm == pytest.approx(85.0)


def test_closing_on_nothing_is_no_part_and_a_part_slipping_out_is_lost(rig):
    driver, model, _ = rig
    driver.recover()
    model.part_width_mm = None
    with pytest.raises(DeviceError, match="after the grip the gripper is NO_PART, not HOLDING"):
        driver.grip(40.0, 30.0)
    driver.home()
    model.part_width_mm = 30.0
    driver.grip(40.0, 30.0)
    model.lose_object = True  # the fingers close on through where the part was
    seen = {driver.state().state}
    deadline = time.monotonic() + 2.0
    while "LOST" not in seen and time.monotonic() < deadline:
        seen.add(driver.state().state)
    assert seen <= {"GRIPPING", "LOST"} and "LOST" in seen
    assert driver.state().width_mm == 0.0


def test_a_status_that_still_tells_of_the_last_motion_is_not_taken_for_the_new_one(rig):
    driver, model, _ = rig
    driver.recover()
    model.motion_delay_s = 0.15  # gPR echoes at once, gOBJ changes only when the fingers start
    held = driver.grip(40.0, 30.0)
    assert held.state == "HOLDING" and held.width_mm == pytest.approx(30.0, abs=0.5)
    driver.open_to(60.0)
    assert driver.state().width_mm == pytest.approx(60.0, abs=0.5)
    driver.open_to(70.0)  # from one opening to another: gOBJ reads 3 before and after
    assert driver.state().width_mm == pytest.approx(70.0, abs=0.5)


@pytest.mark.parametrize("code", sorted(FAULTS))
def test_a_fault_is_named_in_words_and_a_major_one_is_cleared_only_by_recover(rig, code):
    driver, model, _ = rig
    driver.recover()
    model.fault(code)
    with pytest.raises(RobotiqFault, match=f"0x{code:02X}: {FAULTS[code][:20]}") as raised:
        driver.open_to(50.0)
    assert raised.value.code == code
    assert driver.state().state == "ERROR"
    if code in MAJOR_FAULTS:
        assert driver.recover().startswith(f"major fault 0x{code:02X}")
        assert driver.state().state == "IDLE"


def test_a_refused_activation_is_an_activation_fault(rig):
    driver, model, _ = rig
    model.refuse_activation = True
    with pytest.raises(RobotiqFault, match="activation: major fault 0x0D: activation fault"):
        driver.recover()


def test_a_slow_activation_times_out(rig):
    driver, model, _ = rig
    model.activation_s = 5.0
    with pytest.raises(DeviceTimeout, match="activation: not done within 2 s"):
        driver.recover()


def test_a_link_that_drops_or_goes_silent_is_an_error_naming_the_link():
    model = FakeRobotiqModel()
    urcap = FakeRobotiqUrcap(model)
    try:
        with Robotiq(UrcapLink("127.0.0.1", urcap.port, timeout_s=0.3)) as driver:
            urcap.drop_on = "GET"
            with pytest.raises(
                DeviceError, match=r"URCap socket 127.0.0.1:\d+: the controller closed the connection"
            ):
                driver.state()
        urcap.drop_on, urcap.mute_on = None, "GET STA"
        with (
            Robotiq(UrcapLink("127.0.0.1", urcap.port, timeout_s=0.3)) as driver,
            pytest.raises(DeviceTimeout, match="no answer to 'GET STA' within 0.3 s"),
        ):
            driver.state()
    finally:
        urcap.close()
    modbus = FakeRobotiqModbus(model)
    try:
        with Robotiq(ModbusLink(host="127.0.0.1", tcp_port=modbus.port, timeout_s=0.3)) as driver:
            modbus.silent = True
            with pytest.raises(
                DeviceTimeout, match=r"Modbus RTU 127.0.0.1:\d+: no answer to the status read"
            ):
                driver.state()
    finally:
        modbus.close()
    with pytest.raises(DeviceError, match="cannot connect"):
        Robotiq(UrcapLink("127.0.0.1", urcap.port, timeout_s=0.3)).connect()


def test_nonsense_answers_are_refused():
    model = FakeRobotiqModel()
    urcap = FakeRobotiqUrcap(model)
    urcap._answer = lambda line: "OBJ banana" if line.startswith("GET") else "ack"  # type: ignore[method-assign]
    try:
        with (
            Robotiq(UrcapLink("127.0.0.1", urcap.port, timeout_s=0.3)) as driver,
            pytest.raises(DeviceError, match=r"'GET ACT' answered 'OBJ banana', not 'ACT <number>'"),
        ):
            driver.state()
    finally:
        urcap.close()


EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "real-rig-robotiq.yaml"


def test_the_documented_robotiq_campaign_opens_a_robotiq_with_the_datasheets_map():
    from gripforce.experiment.campaign import Campaign
    from gripforce.experiment.open_rig import open_rig

    rig = open_rig(Campaign.load(EXAMPLE))  # connects to nothing until entered
    assert isinstance(rig.gripper, Robotiq) and isinstance(rig.gripper.link, UrcapLink)
    assert rig.gripper.link.port == 63352
    assert rig.description["gripper"] == "Robotiq 2F-85 at URCap socket 192.168.1.10:63352"
    assert rig.description["grip_force_map"]["calibrated"] is False


def _campaign_with(tmp_path, gripper: dict, **grip) -> Path:
    doc = yaml.safe_load(EXAMPLE.read_text())
    doc["rig"]["gripper"] = gripper
    doc["grip"].update(grip)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_a_measured_force_map_is_the_one_used_and_recorded(tmp_path):
    from gripforce.experiment.campaign import Campaign
    from gripforce.experiment.open_rig import open_rig

    table = {"registers": [0, 128, 255], "newtons": [22.0, 122.0, 229.0], "source": "gauge, 2026-12-01"}
    cfg = {"kind": "robotiq", "link": "modbus-rtu", "serial_port": "/dev/ttyUSB0", "force_map": table}
    rig = open_rig(Campaign.load(_campaign_with(tmp_path, cfg)))
    assert rig.gripper.force_map.to_register(122.0) == 128
    assert rig.description["grip_force_map"] == {**table, "calibrated": True}
    assert rig.description["gripper"] == "Robotiq 2F-85 at Modbus RTU /dev/ttyUSB0"


@pytest.mark.parametrize(
    "gripper, says",
    [
        ({"kind": "robotiq", "link": "urcap-socket"}, "link urcap-socket: give host"),
        (
            {"kind": "robotiq", "link": "modbus-rtu", "host": "10.0.0.2", "serial_port": "/dev/ttyUSB0"},
            "link modbus-rtu: give serial_port (an RS-485 adapter) or host (a gateway), one",
        ),
        ({"kind": "robotiq", "link": "rs232", "host": "h"}, "link"),
        ({"kind": "robotic", "host": "h"}, "rig.gripper.kind must be 'wsg50' or 'robotiq'"),
        (
            {
                "kind": "robotiq",
                "link": "urcap-socket",
                "host": "h",
                "force_map": {"registers": [0, 255], "newtons": [50, 40], "source": "x"},
            },
            "newtons must increase",
        ),
    ],
)
def test_a_bad_gripper_config_is_refused_by_name(tmp_path, gripper, says):
    from gripforce.experiment.campaign import Campaign

    with pytest.raises(GripforceError, match=re.escape(says)):
        Campaign.load(_campaign_with(tmp_path, gripper))


def test_the_opening_must_lie_within_the_stroke_and_old_wsg_fields_still_load(tmp_path):
    from gripforce.experiment.campaign import Campaign
    from gripforce.experiment.open_rig import open_rig

    wide = _campaign_with(tmp_path, {"kind": "robotiq", "link": "urcap-socket", "host": "h"}, opening_mm=110)
    with pytest.raises(
        GripforceError,
        match="grip.opening_mm = 110: beyond the Robotiq 2F-85 at URCap socket h:63352's 85 mm stroke",
    ):
        open_rig(Campaign.load(wide))
    doc = yaml.safe_load(EXAMPLE.read_text())
    del doc["rig"]["gripper"]
    doc["rig"].update(gripper_host="192.168.1.20", gripper_port=1000)
    old = tmp_path / "old.yaml"
    old.write_text(yaml.safe_dump(doc))
    camp = Campaign.load(old)
    assert camp.rig.gripper.kind == "wsg50" and camp.rig.gripper.host == "192.168.1.20"
    doc["rig"]["gripper"] = {"kind": "wsg50", "host": "192.168.1.20"}
    old.write_text(yaml.safe_dump(doc))
    with pytest.raises(
        GripforceError, match="give gripper, or the older gripper_host and gripper_port, not both"
    ):
        Campaign.load(old)


def _activated(fakes) -> None:
    with Robotiq(UrcapLink("127.0.0.1", fakes["gripper_link"].port, timeout_s=0.5)) as driver:
        driver.recover()


def test_calibrate_grip_records_a_measured_force_map_that_a_campaign_takes(tmp_path, capsys, monkeypatch):
    from gripforce.cli import main
    from gripforce.experiment.campaign import Campaign
    from tests.fakes.real_rig import fake_real_rig

    with fake_real_rig(tmp_path, gripper="robotiq-urcap") as (camp, fakes):
        _activated(fakes)
        out = tmp_path / "map.yaml"
        monkeypatch.setattr("sys.stdin", io.StringIO("24.5\n118\n231\n"))
        code = main(["rig", "calibrate-grip", str(camp), "--out", str(out), "--registers", "0,128,255"])
        printed = capsys.readouterr()
        assert code == 0, printed.err
        forces = [line.rsplit("force=", 1)[1] for line in fakes["gripper"].log if "pos=255" in line]
        assert forces == ["0", "128", "255"]  # closed on the gauge at each setting, opened between
        assert fakes["gripper"].status()["PRE"] < 255
        table = yaml.safe_load(out.read_text())["force_map"]
        assert table["registers"] == [0, 128, 255] and table["newtons"] == [24.5, 118.0, 231.0]
        assert "Robotiq 2F-85 at URCap socket" in table["source"]
        doc = yaml.safe_load(camp.read_text())
        doc["rig"]["gripper"]["force_map"] = table
        camp.write_text(yaml.safe_dump(doc))
        assert Campaign.load(camp).rig.gripper.force_map.newtons == [24.5, 118.0, 231.0]

        code = main(
            [
                "rig",
                "calibrate-grip",
                str(camp),
                "--out",
                str(out),
                "--registers",
                "0,1,2",
                "--readings",
                "1,2,3",
            ]
        )
        assert code == 1 and "exists; a force map is not overwritten" in capsys.readouterr().err
        bad = tmp_path / "bad.yaml"
        code = main(
            [
                "rig",
                "calibrate-grip",
                str(camp),
                "--out",
                str(bad),
                "--registers",
                "0,255",
                "--readings",
                "90,40",
            ]
        )
        err = capsys.readouterr().err
        assert code == 1 and "the gauge readings [90.0, 40.0] N" in err and "newtons must increase" in err
        assert not bad.exists()


def test_calibrate_grip_refuses_a_wsg50_and_a_gripper_not_activated(tmp_path, capsys):
    from gripforce.cli import main
    from tests.fakes.real_rig import fake_real_rig

    (tmp_path / "w").mkdir()
    (tmp_path / "r").mkdir()
    with fake_real_rig(tmp_path / "w") as (camp, _):
        code = main(
            [
                "rig",
                "calibrate-grip",
                str(camp),
                "--out",
                str(tmp_path / "m.yaml"),
                "--registers",
                "0,9",
                "--readings",
                "1,2",
            ]
        )
        assert code == 1 and "is not a Robotiq" in capsys.readouterr().err
    with fake_real_rig(tmp_path / "r", gripper="robotiq-modbus") as (camp, fakes):
        code = main(
            [
                "rig",
                "calibrate-grip",
                str(camp),
                "--out",
                str(tmp_path / "m.yaml"),
                "--registers",
                "0,9",
                "--readings",
                "1,2",
            ]
        )
        assert code == 1 and "not activated" in capsys.readouterr().err
        code = main(
            [
                "rig",
                "calibrate-grip",
                str(camp),
                "--out",
                str(tmp_path / "m.yaml"),
                "--registers",
                "0,300",
                "--readings",
                "1,2",
            ]
        )
        assert (
            code == 1
            and "--registers [0, 300]: two or more force settings within 0..255" in capsys.readouterr().err
        )
        assert not [line for line in fakes["gripper"].log if "pos=255" in line]
