"""The Cortex-M4F firmware built with arm-none-eabi-gcc and run under QEMU (mps2-an386)
in the loop: the HIL ride equals the in-process ride of the same float C, and corrupted,
dropped and future frames and a silent host are detected, counted, held, then cut.

Needs the apt packages gcc-arm-none-eabi, libnewlib-arm-none-eabi and qemu-system-arm
(and a host C compiler for the in-process comparison); skipped without them.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from unicyclist.cli import main
from unicyclist.export import cortex_m4
from unicyclist.export.compiled import c_compiler
from unicyclist.export.riding import names as riding_names
from unicyclist.hil import protocol as P
from unicyclist.hil.link import Channel, QemuLink, qemu_available

_WHY = (
    cortex_m4.arm_toolchain()
    or qemu_available()
    or (None if c_compiler() else "no host C compiler")
)
pytestmark = pytest.mark.skipif(_WHY is not None, reason=f"firmware under QEMU: {_WHY}")

HOLD = 3


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    out = tmp_path_factory.mktemp("m4") / "fw"
    argv = [
        "export",
        "firmware",
        "--target",
        "cortex-m4f",
        "--controller",
        "robust",
        "--hold-samples",
        str(HOLD),
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    return out


def test_export_builds_both_ports(project, capsys):
    m = json.loads((project / "manifest.json").read_text())
    assert m["precision"] == "float"
    assert m["cortex_m4"]["hold_samples"] == HOLD
    assert m["cortex_m4"]["protocol_version"] == P.VERSION
    for port in cortex_m4.PORTS:
        assert (project / "build" / f"firmware-{port}.elf").is_file()
    sizes = cortex_m4.elf_sizes(project / "build" / "firmware-mps2_an386.elf")
    assert 0 < sizes["text"] < 64 * 1024


def test_board_mode_builds(project, tmp_path):
    """--board-sensors: the fixed-rate loop on the board's own sensors compiles too."""
    d = tmp_path / "board"
    shutil.copytree(project, d, ignore=shutil.ignore_patterns("build"))
    cfg = d / "uc_config.h"
    text = cfg.read_text()
    assert "#define UC_LINK_SENSORS 1" in text
    cfg.write_text(text.replace("#define UC_LINK_SENSORS 1", "#define UC_LINK_SENSORS 0"))
    for port in cortex_m4.PORTS:
        assert cortex_m4.build(d, port).is_file()


def _ride(project, **kw):
    from unicyclist.design.spec import thesis_spec
    from unicyclist.hil.loop import ride
    from unicyclist.params import preset
    from unicyclist.sim import scenarios

    sim = scenarios.build(
        "ride",
        preset("thesis"),
        thesis_spec(),
        plant="full",
        duration=kw.pop("duration", 1.0),
        seed=1,
    )
    with QemuLink(project / "build" / "firmware-mps2_an386.elf") as q:
        res, stats = ride(sim, Channel(q), **kw)
    return sim, res, stats


def test_hil_ride_equals_the_in_process_firmware(project):
    from unicyclist.export.compiled import with_c_controller
    from unicyclist.sim.loop import simulate

    sim, res, stats = _ride(project, deadline_ms=5000)
    ref = simulate(with_c_controller(sim, f"c:{project}"))
    assert [e.to_dict() for e in res.events] == [e.to_dict() for e in ref.events]
    assert res.states.shape == ref.states.shape
    # the same binary32 arithmetic on both sides; the export's float tolerance is far wider
    assert np.max(np.abs(res.state("psi") - ref.state("psi"))) <= 1e-6
    assert (
        np.max(
            np.abs(res.torque("Gamma_w", commanded=True) - ref.torque("Gamma_w", commanded=True))
        )
        <= 1e-5
    )
    fw = stats["firmware"]
    assert fw["accepted"] == res.states.shape[0]
    assert fw["crc_errors"] == fw["malformed"] == fw["dropped"] == fw["held"] == 0
    assert stats["host"]["commands"] == {"ok": res.states.shape[0]}


def test_faults_are_detected_counted_and_held(project):
    inject = {20: "corrupt", 40: "drop", 60: "future"}
    _, res, stats = _ride(project, duration=0.8, deadline_ms=200, inject=inject)
    fw, host = stats["firmware"], stats["host"]
    assert fw["crc_errors"] + fw["malformed"] == 1  # the corrupted frame
    assert fw["future"] == 1
    assert fw["dropped"] == 2  # samples 20 and 40 had no good frame
    assert fw["held"] == fw["missed"] == 2 and fw["cuts"] == 0
    assert host["commands"] == {"holding": 2, "ok": res.states.shape[0] - 2}
    assert host["injected"] == {"corrupt": 1, "drop": 1, "future": 1}
    # the result records each sample's safety byte (the record after sample k is row k + 1)
    safety = res.estimate("safety")
    assert np.flatnonzero(safety == 1).tolist() == [21, 41]


def test_silent_host_is_held_then_cut(project):
    sensor = dict.fromkeys(P.LAYOUTS["sensor"][1], 0.0)
    with QemuLink(project / "build" / "firmware-mps2_an386.elf") as q:
        ch = Channel(q)
        ch.request("param_write", 0, "param_value", index=3, value=50.0)
        ch.request("mode", 0, "telemetry", mode=1)
        for k in range(3):
            ch.send("sensor", k, **sensor)
            assert ch.expect("command", k)["safety"] == 0
        got = [ch.expect("command", timeout=2.0) for _ in range(HOLD + 1)]
        assert all(f is not None for f in got)
        assert [f.seq for f in got] == list(range(3, 4 + HOLD))
        assert [f["safety"] for f in got] == [1] * HOLD + [2]
        assert all(f["reason"] == 1 for f in got)  # no sensor frame by the deadline
        cut = got[-1]
        assert cut["Gamma_w"] == cut["Gamma_t"] == 0.0
        assert ch.expect("command", timeout=0.3) is None  # cut: no more holds
        tel = ch.request("telemetry_request", 0, "telemetry")
        assert (tel["held"], tel["cuts"]) == (HOLD, 1)
        assert any("no sensor frame" in line for line in ch.logs)
        # a sensor frame after the cut is answered, with zero torque, until re-armed
        ch.send("sensor", 10, **sensor)
        f = ch.expect("command", 10)
        assert (f["safety"], f["reason"], f["Gamma_w"]) == (2, 1, 0.0)
        # stop, parameters out of range
        ch.request("mode", 0, "telemetry", mode=1)
        ch.send("stop", 0)
        f = ch.expect("command", 0)
        assert (f["safety"], f["reason"]) == (2, 4)
        with pytest.raises(Exception, match="refused"):
            ch.request("param_write", 0, "param_value", index=4, value=2.0)
        with pytest.raises(Exception, match="refused"):
            ch.request("param_write", 0, "param_value", index=1, value=0.5)
        # a stale frame (seq not newer than the last accepted) is counted, not used
        ch.request("param_write", 0, "param_value", index=3, value=5000.0)
        ch.request("mode", 100, "telemetry", mode=1)
        ch.send("sensor", 100, **sensor)
        assert ch.expect("command", 100)["safety"] == 0
        ch.send("sensor", 100, **sensor)
        ch.send("sensor", 101, **sensor)
        assert ch.expect("command", 101)["safety"] == 0
        tel = ch.request("telemetry_request", 0, "telemetry")
        assert (tel["stale"], tel["accepted"]) == (1, 5)
        assert "waiting for a mode frame" in q.log()


def test_hil_command_writes_a_result(project, tmp_path, capsys):
    out = tmp_path / "run"
    argv = [
        "hil",
        "ride",
        "--qemu",
        str(project),
        "--duration",
        "0.3",
        "--deadline-ms",
        "300",
        "--inject",
        "10:drop",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    for name in ("data.csv", "data.nc", "events.json", "hil.json", "ride.png"):
        assert (out / name).is_file(), name
    stats = json.loads((out / "hil.json").read_text())
    # the dropped frame is held once; a loaded machine can make QEMU miss a deadline or
    # two more, each held too: the host's count of held commands is the firmware's
    held = stats["firmware"]["held"]
    assert stats["firmware"]["dropped"] == 1 and held >= 1
    assert stats["host"]["commands"]["holding"] == held
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert report["status"] == "completed"
    missed = stats["firmware"]["missed"]
    assert (
        f"link anomalies: firmware dropped 1; firmware missed {missed}; firmware held {held}"
        in captured.err
    )
    assert stats["firmware_robot"] == "same"
    # unicyclist animate reads it as it reads a simulate result
    assert main(["animate", str(out), "--out", str(tmp_path / "a.html")]) == 0
    assert (tmp_path / "a.html").stat().st_size > 1000
    capsys.readouterr()
    # not a firmware project
    assert main(["hil", "ride", "--qemu", str(tmp_path), "--out", str(tmp_path / "x")]) == 2
    assert "not a firmware project" in capsys.readouterr().err
    assert main(["hil", "ride", "--qemu", str(project), "--inject", "3:melt"]) == 2


def test_no_pyserial_or_no_port_is_one_line(tmp_path, capsys):
    code = main(
        [
            "hil",
            "ride",
            "--port",
            str(tmp_path / "ttyNONE"),
            "--duration",
            "0.1",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and ("pyserial" in err or "serial port" in err)


def test_qemu_missing_program_is_refused(tmp_path):
    with pytest.raises(Exception, match="no firmware program"):
        QemuLink(tmp_path / "missing.elf")
    assert shutil.which("qemu-system-arm")


OTHERS = [n for n in riding_names() if n != "robust"]


@pytest.mark.slow
@pytest.mark.parametrize("name", OTHERS)
def test_every_riding_controller_rides_under_qemu(name, tmp_path):
    """The other riding controllers of the export, built for the Cortex-M4F: the HIL
    ride under QEMU equals the in-process ride of the same float C."""
    from unicyclist.design.spec import thesis_spec
    from unicyclist.export.compiled import with_c_controller
    from unicyclist.export.generate import build_firmware
    from unicyclist.hil.loop import ride
    from unicyclist.params import preset
    from unicyclist.sim import scenarios
    from unicyclist.sim.loop import simulate

    p, spec = preset("thesis"), thesis_spec()
    fw = build_firmware(p, spec, name, precision="float")
    d = tmp_path / name
    cortex_m4.write_project(fw, d, vectors=False)
    elf = cortex_m4.build(d)
    sim = scenarios.build(
        "ride", p, spec, plant="full", duration=0.6, seed=1, options={"controller": name}
    )
    with QemuLink(elf) as q:
        res, stats = ride(sim, Channel(q), deadline_ms=5000)
    ref = simulate(with_c_controller(sim, f"c:{d}"))
    assert [e.to_dict() for e in res.events] == [e.to_dict() for e in ref.events]
    assert np.max(np.abs(res.state("psi") - ref.state("psi"))) <= 1e-6
    assert stats["host"]["commands"] == {"ok": res.states.shape[0]}
