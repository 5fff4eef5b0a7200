"""The exported C firmware against the Python controllers it is generated from: the CSV
harness on the test vectors, sensor faults in every channel, the closed loop on the full
nonlinear plant (double and single precision), the strict compile, the Cortex-M4F
cross-compile and the command line."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from unicyclist.design.spec import thesis_spec
from unicyclist.export import riding, runtime
from unicyclist.export.compiled import (
    c_compiler,
    compile_firmware,
    cross_compile,
    run_harness,
    with_c_controller,
)
from unicyclist.export.generate import (
    INPUT_COLUMNS,
    build_firmware,
    c_sources,
    replay,
    write_firmware,
)
from unicyclist.params import preset
from unicyclist.sim import scenarios
from unicyclist.sim.actuators import ActuatorConfig, actuator_preset
from unicyclist.sim.friction import YawFriction
from unicyclist.sim.loop import simulate

pytestmark = pytest.mark.skipif(
    c_compiler() is None, reason="no C compiler on this machine: the firmware cannot be built"
)

LIMITS = (10.0, 5.0)  # motor N m
CONTROLLERS = riding.names()


@pytest.fixture(scope="module")
def thesis():
    return preset("thesis"), thesis_spec()


@pytest.fixture(scope="module")
def exported(thesis, tmp_path_factory):
    """name -> (Firmware, folder, harness program), double precision."""
    p, spec = thesis
    out = {}
    for name in CONTROLLERS:
        fw = build_firmware(p, spec, name, torque_limits=LIMITS)
        d = tmp_path_factory.mktemp(name)
        write_firmware(fw, d)
        exe = compile_firmware(d, d / "harness")
        out[name] = (fw, d, exe)
    return out


def _csv(rows):
    lines = [",".join(INPUT_COLUMNS)]
    lines += [",".join(f"{v:.17g}" for v in r) for r in rows]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("name", CONTROLLERS)
def test_harness_reproduces_test_vectors(exported, name):
    """The compiled harness gives the Python controller's torques on the closed-loop
    test vectors within 1e-9 N m, and the same status at every sample."""
    _fw, d, exe = exported[name]
    text = (d / "test_vectors.csv").read_text()
    header = text.splitlines()[0].split(",")
    assert header == [*INPUT_COLUMNS, "Gamma_w", "Gamma_t", "status"]
    ref = np.loadtxt(d / "test_vectors.csv", delimiter=",", skiprows=1)
    assert ref.shape[0] >= 1000
    got = run_harness(exe, text)
    assert got.shape == (ref.shape[0], 3)
    np.testing.assert_allclose(got[:, :2], ref[:, -3:-1], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(got[:, 2], ref[:, -1])
    # the run exercised the controller: both motors work, the heading turned (the mission
    # supervisor's exercise turns by 0.3 rad, from rest to rest)
    assert np.abs(ref[:, -3]).max() > 1e-3 and np.abs(ref[:, -2]).max() > 1e-3
    psi = ref[:, INPUT_COLUMNS.index("psi_meas")]
    if name == "mission":  # held, rode, turned, stopped
        om_c = ref[:, INPUT_COLUMNS.index("Omega_c")]
        om = ref[:, INPUT_COLUMNS.index("Omega_meas")]
        assert om_c[0] == 0.0 and om_c[-1] == 0.0 and om.max() > 2.5
        assert ref[:, INPUT_COLUMNS.index("psi_c")].max() == pytest.approx(0.3)
        assert np.ptp(psi[om_c > 0]) > 0.2 and abs(om[-50:]).mean() < 1.5
    else:
        assert psi[-1] > 0.5


@pytest.mark.parametrize("name", CONTROLLERS)
def test_c_is_self_contained(exported, name):
    """C99 with only math.h, stdint.h, stddef.h; no heap; no writable global data;
    the gains as one const table printed with full precision."""
    fw, d, _exe = exported[name]
    src = (d / "unicyclist_controller.c").read_text()
    hdr = (d / "unicyclist_controller.h").read_text()
    inc = set(re.findall(r"#include [<\"]([^>\"]+)[>\"]", src + hdr))
    assert inc == {"math.h", "stdint.h", "stddef.h", "unicyclist_controller.h"}
    assert not re.search(r"\b(malloc|calloc|realloc|free)\b", src)
    for m in re.finditer(r"^static (?!const)(?!\w+ \*?uc_\w+\()(.*)$", src, re.M):
        pytest.fail(f"writable static: {m.group(0)}")
    # every constant of the controller appears with full precision in the table
    table = re.search(r"UC_C\[\d+\] = \{(.*?)\};", src, re.S).group(1)
    vals = np.array([float(v) for v in table.replace("\n", " ").split(",")])
    np.testing.assert_array_equal(vals, fw.constants)
    obj = d / "controller.o"
    subprocess.run(
        [c_compiler(), "-std=c99", "-O2", "-c", str(d / "unicyclist_controller.c"), "-o", str(obj)],
        check=True,
    )
    if shutil.which("size"):
        out = subprocess.run(["size", "-A", str(obj)], capture_output=True, text=True).stdout
        for ln in out.splitlines():
            parts = ln.split()
            if parts and parts[0] in (".data", ".bss"):
                assert int(parts[1]) == 0, ln


def _nominal(fw, n):
    W = fw.spec.lateral.wheel_speed
    rows = np.zeros((n, len(INPUT_COLUMNS)))
    rows[:, 0] = np.arange(n) * fw.sample_period
    rows[:, 1 + runtime.CHANNELS.index("Omega")] = W
    rows[:, 1 + runtime.CHANNELS.index("Omega_c")] = W
    return rows


@pytest.mark.parametrize("name", CONTROLLERS)
def test_fault_inputs_every_channel(exported, name):
    """NaN, +-inf and huge values in each channel: finite torques within the limits,
    the channel's status bit, and the same answer from C and Python."""
    fw, _d, exe = exported[name]
    faults = [math.nan, math.inf, -math.inf, 1e300, -1e300]
    blocks = []
    expect = []
    for k, ch in enumerate(runtime.CHANNELS):
        for v in faults:
            rows = _nominal(fw, 12)
            rows[4:8, 1 + k] = v  # four bad samples amid good ones
            blocks.append(rows)
            bit = runtime.ST_INVALID + k if not math.isfinite(v) else runtime.ST_RANGE + k
            expect.append((ch, v, bit))
    for rows, (ch, v, bit) in zip(blocks, expect, strict=True):
        got = run_harness(exe, _csv(rows).replace("inf", "inf"))
        py = replay(fw, rows)
        np.testing.assert_array_equal(got, py, err_msg=f"{ch} = {v}")
        assert np.all(np.isfinite(got[:, :2])), (ch, v)
        assert np.all(np.abs(got[:, 0]) <= LIMITS[0]) and np.all(np.abs(got[:, 1]) <= LIMITS[1])
        st = got[:, 2].astype(np.int64)
        assert np.all((st[4:8] >> bit) & 1 == 1), (ch, v, st[4:8])
        assert np.all((st[:4] >> bit) & 1 == 0) and np.all((st[8:] >> bit) & 1 == 0)
        # no other channel is flagged
        others = (st[4:8] & ((1 << 20) - 1)) & ~(1 << bit)
        assert np.all(others == 0), (ch, v)


@pytest.fixture(scope="module")
def exported_float(thesis, tmp_path_factory):
    """name -> (Firmware, folder, harness program), single precision, no test vectors."""
    p, spec = thesis
    out = {}
    for name in CONTROLLERS:
        fw = build_firmware(p, spec, name, precision="float", torque_limits=LIMITS)
        d = tmp_path_factory.mktemp(f"{name}-float")
        write_firmware(fw, d, vectors=False)
        out[name] = (fw, d, compile_firmware(d, d / "harness"))
    return out


BAD_TIMES = [math.nan, math.inf, -math.inf, -1.0, 1e300]


def _riding(fw, n):
    """Nominal rows with a small roll and a heading command, so that every controller
    works (the torques are not zero)."""
    rows = _nominal(fw, n)
    rows[:, 1 + runtime.CHANNELS.index("phi")] = 0.02
    rows[:, 1 + runtime.CHANNELS.index("psi_c")] = 0.3
    return rows


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("name", CONTROLLERS)
def test_fault_time_argument(exported, exported_float, name, precision):
    """A NaN, infinite, negative or huge time (issue 30.5: the bang-bang step once kept a
    non-finite state for 8 samples with status 0): finite torques within the limits, the
    invalid-time bit on exactly those samples, the state finite, and afterwards the same
    torques as the run with good times (the bad time is replaced by the last one plus T,
    which is the good time here). In double precision C equals Python to the bit."""
    fw, _d, exe = (exported if precision == "double" else exported_float)[name]
    nominal = _riding(fw, 24)
    ref = run_harness(exe, _csv(nominal))
    assert np.abs(ref[:, :2]).max() > 1e-4  # the controller works
    tol = 1e-12 if precision == "double" else 1e-4
    for v in BAD_TIMES:
        rows = nominal.copy()
        rows[4:8, 0] = v
        got = run_harness(exe, _csv(rows))
        assert np.all(np.isfinite(got[:, :2])), (name, v)
        assert np.all(np.abs(got[:, 0]) <= LIMITS[0]) and np.all(np.abs(got[:, 1]) <= LIMITS[1])
        st = got[:, 2].astype(np.int64)
        bit = (st >> runtime.ST_TIME) & 1
        np.testing.assert_array_equal(bit, (np.arange(24) >= 4) & (np.arange(24) < 8))
        assert np.all(st >> runtime.ST_FAULT & 1 == 0), (name, v)
        np.testing.assert_allclose(got[:, :2], ref[:, :2], rtol=0, atol=tol, err_msg=f"t = {v}")
        if precision == "double":
            z = fw.initial_state.copy()
            py = np.zeros((24, 3))
            times, inputs = np.ascontiguousarray(rows[:, 0]), np.ascontiguousarray(rows[:, 1:])
            runtime.replay(fw.kernel, times, inputs, fw.constants, z, py)
            np.testing.assert_array_equal(got, py, err_msg=f"t = {v}")
            assert np.all(np.isfinite(z)), (name, v)


def test_nonfinite_state_restarts_controller(thesis):
    """A controller whose state turns non-finite while its torque is still finite (a NaN
    in the compensator's Phi: the torque C z reads the state only from the next sample)
    is restarted at once: zero torque, the fault bit, and its state finite after every
    sample."""
    p, spec = thesis
    fw = build_firmware(p, spec, "lqg", torque_limits=LIMITS)
    c = fw.constants.copy()
    o = int(c[runtime.F_INNER])
    nz = int(c[o])
    assert nz > 0
    c[o + 3 : o + 3 + nz * nz] = math.nan  # Phi
    broken = type(fw)(**{**fw.__dict__, "constants": c})
    rows = _riding(broken, 4)
    z = broken.initial_state.copy()
    for k in range(4):
        out = np.zeros((1, 3))
        times, inputs = rows[k : k + 1, 0].copy(), np.ascontiguousarray(rows[k : k + 1, 1:])
        runtime.replay(broken.kernel, times, inputs, c, z, out)
        assert int(out[0, 2]) >> runtime.ST_FAULT & 1, k
        np.testing.assert_array_equal(out[0, :2], 0.0)
        assert np.all(np.isfinite(z)), k


def test_torque_limit_and_schedule_flags(thesis, tmp_path):
    """A pitch at the clamp asks for more wheel torque than the motor has: limited and
    flagged; a wheel speed outside the schedule is flagged (the lookup holds its end)."""
    p, spec = thesis
    lim = (0.5, 0.02)
    fw = build_firmware(p, spec, "scheduled", torque_limits=lim)
    write_firmware(fw, tmp_path, vectors=False)
    exe = compile_firmware(tmp_path, tmp_path / "harness")
    rows = _nominal(fw, 30)
    rows[:, 1 + runtime.CHANNELS.index("theta")] = 1.5
    rows[:, 1 + runtime.CHANNELS.index("phi")] = 0.5
    _lo, hi = fw.schedule
    rows[15:, 1 + runtime.CHANNELS.index("Omega")] = 1.5 * hi
    got = run_harness(exe, _csv(rows))
    np.testing.assert_array_equal(got, replay(fw, rows))
    st = got[:, 2].astype(np.int64)
    for k, bit in ((0, runtime.ST_LIMIT_W), (1, runtime.ST_LIMIT_T)):
        at = np.abs(got[:, k]) == lim[k]
        assert np.all(np.abs(got[:, k]) <= lim[k])
        assert at[10:].sum() >= 15  # once the observer has caught up the motor saturates
        np.testing.assert_array_equal((st >> bit) & 1, at.astype(np.int64))
    sched = (st >> runtime.ST_SCHEDULE) & 1
    assert sched[15:].all() and not sched[:15].any()


def test_nonfinite_torque_restarts_controller(thesis):
    """A controller that produces NaN (a broken design) gives zero torque, the fault bit,
    and starts again from its initial state."""
    p, spec = thesis
    fw = build_firmware(p, spec, "lqg", torque_limits=LIMITS)
    c = fw.constants.copy()
    o = int(c[runtime.F_INNER])  # the compensator: nz, nv, nw, Phi, Gamma, C, D, ...
    nz, nv, nw = (int(v) for v in c[o : o + 3])
    o_d = o + 3 + nz * nz + nz * nv + nw * nz
    c[o_d : o_d + nw * nv] = math.nan  # a NaN feedthrough: every torque is NaN
    broken = type(fw)(**{**fw.__dict__, "constants": c})
    rows = _nominal(broken, 3)
    got = replay(broken, rows)
    np.testing.assert_array_equal(got[:, :2], 0.0)
    assert np.all(got[:, 2].astype(np.int64) >> runtime.ST_FAULT & 1)
    z = broken.initial_state.copy()
    runtime.replay(
        broken.kernel, rows[:, 0].copy(), np.ascontiguousarray(rows[:, 1:]), c, z, np.zeros((3, 3))
    )
    n = runtime.S_INNER
    np.testing.assert_array_equal(z[n:], broken.initial_state[n:])  # restarted


CLOSED_LOOP = [
    ("lqg", "fig-4.8.2.5", {}),
    ("bangbang", "fig-6.6.1", {}),
    ("bangbang-settle", "ride", {"controller": "bangbang-settle", "heading_step": 1.0}),
    ("scheduled", "schedule-ramp", {}),
    ("fixed", "schedule-ramp", {"gains": "fixed"}),
    ("lqg", "ride-turn", {}),
]


@pytest.mark.parametrize(("name", "scenario", "options"), CLOSED_LOOP)
def test_closed_loop_c_equals_python(exported, thesis, name, scenario, options):
    """On the full nonlinear plant the C controller in the loop gives the scenario's
    Python controller's torques within 1e-9 N m at every sample, trajectories within
    1e-6 rad, and the same events (stick-slip, falls)."""
    p, spec = thesis
    _fw, d, _exe = exported[name]
    sim = _scenario(scenario, p, spec, options)
    a = simulate(sim)
    b = simulate(with_c_controller(sim, f"c:{d}"))
    assert a.time.shape == b.time.shape
    np.testing.assert_allclose(b.commands, a.commands, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.states, a.states, rtol=0, atol=1e-6)
    assert [(e.kind, e.time) for e in a.events] == [(e.kind, e.time) for e in b.events]


def _scenario(scenario, p, spec, options):
    """The scenario with the firmware's torque limits. The settle mode allows for the
    turntable motor's lag: it rides the thesis's motor lags (which its export assumes)
    under stick-slip friction (kinematic 2 N m, stiction 3 N m, as fig-6.6.1)."""
    limits = dict(zip(runtime.OUTPUTS, LIMITS, strict=False))
    if options.get("controller") == "bangbang-settle":
        sim = scenarios.build(
            scenario,
            p,
            spec,
            plant="full",
            duration=10.0,
            options={**options, "actuators": "thesis"},
            friction=YawFriction.from_ratio(2.0, 1.5),
        )
        return sim.with_(actuators=actuator_preset("thesis", limits=limits))
    sim = scenarios.build(scenario, p, spec, plant="full", options=options)
    return sim.with_(actuators=ActuatorConfig(limits=limits))


@pytest.mark.slow
@pytest.mark.parametrize(("name", "scenario", "options"), CLOSED_LOOP)
def test_closed_loop_float(thesis, tmp_path, name, scenario, options):
    """Single precision: the same outcome (fall or not, at the same sample), the same
    events and the heading within 1e-3 rad of the double-precision run, for the linear
    controllers and for the amplitude-modulated bang-bang (a heading step under
    stick-slip friction, 10 s). The thesis's fixed pulses are not: their loop amplifies
    any difference (in double precision a 1e-10 rad roll offset grows to 0.05 rad and
    changes the stick-slip events within 5 s), so a rounding difference runs the limit
    cycle out of phase after 5 s; until then the heading agrees within 1e-3 rad, and
    afterwards it stays in the limit cycle around the command."""
    p, spec = thesis
    fw = build_firmware(p, spec, name, precision="float", torque_limits=LIMITS)
    write_firmware(fw, tmp_path, vectors=False)
    sim = _scenario(scenario, p, spec, options)
    a = simulate(sim)
    b = simulate(with_c_controller(sim, f"c:{tmp_path}"))
    assert a.time.shape == b.time.shape
    assert (a.stop_event is None) == (b.stop_event is None)
    ipsi = a.state_names.index("psi")
    dpsi = np.abs(a.states[:, ipsi] - b.states[:, ipsi])
    if a.stop_event is not None:  # compare the ride, not the tumble after the fall
        dpsi = dpsi[a.time < a.stop_event.time - 1.0]
    if name == "bangbang":
        assert dpsi[a.time <= 4.0].max() < 1e-3
        psi_c = 1.0
        assert abs(b.states[-1, ipsi] - psi_c) < 0.1
    else:
        assert dpsi.max() < 1e-3
        assert [e.kind for e in a.events] == [e.kind for e in b.events]
        ta, tb = (np.array([e.time for e in r.events]) for r in (a, b))
        np.testing.assert_allclose(tb, ta, rtol=0, atol=a.time[1] - a.time[0])


def test_cross_compile_cortex_m4(exported):
    """Cortex-M4F object within 32 KiB of code and constants, 64 KiB for the mission
    supervisor, whose station policy's network (about 4,900 weights, in double here) is
    flash-resident (issue 25's bound); skipped without the compiler (.ci/run installs
    Debian's gcc-arm-none-eabi)."""
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip("arm-none-eabi-gcc not installed")
    for name, (_fw, d, _exe) in exported.items():
        s = cross_compile(d)
        assert s is not None and s["data"] == 0
        bound = 64 if name == "mission" else 32
        assert 0 < s["text"] + s["rodata"] <= bound * 1024, (name, s)


def test_manifest(exported):
    fw, d, _exe = exported["bangbang"]
    m = json.loads((d / "manifest.json").read_text())
    assert m["controller"] == "bangbang" and m["precision"] == "double"
    assert m["sample_period"] == fw.sample_period
    assert m["schedule_range"] == list(fw.schedule)
    assert m["sizes"]["state_bytes"] <= 1024
    assert m["torque_limits"] == {"Gamma_w": LIMITS[0], "Gamma_t": LIMITS[1]}
    assert m["test_vectors"] > 0
    readme = (d / "README.md").read_text()
    assert "cc -std=c99" in readme and "uc_step(&state" in readme


def test_generation_is_deterministic(exported):
    fw, d, _exe = exported["fixed"]
    assert c_sources(fw)["unicyclist_controller.c"] == (d / "unicyclist_controller.c").read_text()


def _cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "unicyclist", *args], capture_output=True, text=True, cwd=cwd
    )


@pytest.mark.slow
def test_cli_export_and_simulate(tmp_path):
    d = tmp_path / "fw"
    p = _cli(
        "export", "firmware", "--controller", "fixed", "--torque-limit", "10", "5", "--out", str(d)
    )
    assert p.returncode == 0, p.stderr
    rep = json.loads(p.stdout)
    assert rep["max_abs_torque_diff"] <= 1e-9 and rep["status_equal"]
    for f in (
        "unicyclist_controller.h",
        "unicyclist_controller.c",
        "harness.c",
        "test_vectors.csv",
        "manifest.json",
        "README.md",
    ):
        assert (d / f).is_file()
    s = _cli(
        "simulate",
        "fig-4.8.2.5",
        "--plant",
        "full",
        "--duration",
        "2",
        "--controller",
        f"c:{d}",
        "--out",
        str(tmp_path / "sim"),
    )
    assert s.returncode == 0, s.stderr
    assert json.loads(s.stdout)["status"] == "completed"


def test_cli_bad_input(tmp_path):
    p = _cli("export", "firmware", "--controller", "nope", "--out", str(tmp_path))
    assert p.returncode == 2 and "nope" in p.stderr
    p = _cli("export", "firmware", "--range", "psi_dot", "3", "1", "--out", str(tmp_path))
    assert p.returncode == 2 and "lo < hi" in p.stderr and "Traceback" not in p.stderr
    p = _cli("export", "firmware", "--torque-limit", "0", "1", "--out", str(tmp_path))
    assert p.returncode == 2 and "Gamma_w" in p.stderr and "Traceback" not in p.stderr
    p = _cli("simulate", "fig-4.8.2.5", "--plant", "full", "--controller", f"c:{tmp_path}/x")
    assert p.returncode == 2 and "manifest.json" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.parametrize("precision", ["double", "float"])
def test_other_robot_and_sample_period(tmp_path, precision):
    """Another robot (heavier turntable, faster wheel), another sample period: the export
    compiles with the strict flags and reproduces its own test vectors (exactly in
    double precision, closely in single)."""
    p = preset("thesis").replace(m_t=20.0, r_w=0.25)
    spec = thesis_spec()
    fw = build_firmware(
        p, spec, "fixed", precision=precision, sample_period=0.005, torque_limits=LIMITS
    )
    write_firmware(fw, tmp_path)
    hdr = (tmp_path / "unicyclist_controller.h").read_text()
    T = re.search(r"#define UC_SAMPLE_PERIOD (\S+)", hdr).group(1)
    assert float(T.rstrip("f")) == pytest.approx(0.005, rel=1e-7)
    assert f"typedef {precision} uc_real;" in hdr
    exe = compile_firmware(tmp_path, tmp_path / "harness")
    ref = np.loadtxt(tmp_path / "test_vectors.csv", delimiter=",", skiprows=1)
    got = run_harness(exe, (tmp_path / "test_vectors.csv").read_text())
    tol = 1e-9 if precision == "double" else 1e-3
    np.testing.assert_allclose(got[:, :2], ref[:, -3:-1], rtol=0, atol=tol)


@pytest.mark.slow
def test_cli_design_that_falls_exits_1(tmp_path):
    """Too slow a sample period: the firmware is written and equals the Python step, but
    the test-vector ride falls, which is reported with exit status 1."""
    p = _cli(
        "export",
        "firmware",
        "--controller",
        "lqg",
        "--sample-period",
        "0.08",
        "--out",
        str(tmp_path),
    )
    assert p.returncode == 1, p.stderr
    rep = json.loads(p.stdout)
    assert rep["test_vector_run"].startswith("stopped: fall")
    assert rep["max_abs_torque_diff"] <= 1e-9
    assert "fell" in p.stderr and "Traceback" not in p.stderr
    m = json.loads((tmp_path / "manifest.json").read_text())
    assert m["test_vector_run"]["fell"] is True


def test_default_torque_limits_are_the_motors_peaks(tmp_path):
    """Without --torque-limit the firmware limits the torques at the peak torques of the
    robot's motors: the thesis robot's (chapter 2.2.1), a file's [motors] table, or the
    default scaled to the robot; the manifest and README state them and their basis."""
    from unicyclist.params import default_motor_limits, motor_preset

    spec = thesis_spec()
    thesis = motor_preset("thesis")
    fw = build_firmware(preset("thesis"), spec, "fixed")
    assert fw.torque_limits == (thesis.wheel_peak, thesis.turntable_peak)
    assert "chapter 2.2.1" in fw.torque_limit_basis
    small = preset("thesis").replace(m_w=1.0, m_f=3.0, m_t=1.0, r_w=0.1)
    fw = build_firmware(small, spec, "fixed")
    scaled = default_motor_limits(small)
    assert fw.torque_limits == (scaled.wheel_peak, scaled.turntable_peak)
    assert fw.torque_limits[1] < thesis.turntable_peak and "scaled" in fw.torque_limit_basis
    write_firmware(fw, tmp_path, vectors=False)
    m = json.loads((tmp_path / "manifest.json").read_text())
    assert m["torque_limits"] == {"Gamma_w": scaled.wheel_peak, "Gamma_t": scaled.turntable_peak}
    assert "scaled" in m["torque_limit_basis"]
    readme = (tmp_path / "README.md").read_text()
    assert f"turntable {scaled.turntable_peak:.6g} N m" in readme
    # a [motors] table in the parameter file, through the command line; --torque-limit wins
    pfile = tmp_path / "robot.toml"
    pfile.write_text(
        _thesis_toml() + "\n[motors]\nwheel_continuous = 1.0\nwheel_peak = 2.5\n"
        "turntable_continuous = 0.5\nturntable_peak = 1.5\n"
    )
    out = tmp_path / "fw"
    p = _cli(
        "export",
        "firmware",
        "--params",
        str(pfile),
        "--controller",
        "fixed",
        "--no-check",
        "--out",
        str(out),
    )
    assert p.returncode == 0, p.stderr
    rep = json.loads(p.stdout)
    assert rep["torque_limits"] == {"Gamma_w": 2.5, "Gamma_t": 1.5}
    assert str(pfile) in rep["torque_limit_basis"]
    out2 = tmp_path / "fw2"
    p = _cli(
        "export",
        "firmware",
        "--params",
        str(pfile),
        "--controller",
        "fixed",
        "--no-check",
        "--torque-limit",
        "4",
        "0.75",
        "--out",
        str(out2),
    )
    assert p.returncode == 0, p.stderr
    m = json.loads((out2 / "manifest.json").read_text())
    assert m["torque_limits"] == {"Gamma_w": 4.0, "Gamma_t": 0.75}
    assert m["torque_limit_basis"].startswith("given")


def _thesis_toml():
    from unicyclist.params import dumps

    return dumps(preset("thesis"))
