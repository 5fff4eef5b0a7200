"""The Cortex-M4F project's fixed files (package data), the protocol in C against the
host's (unicyclist.hil.protocol), and the export options that must be refused.

The building and running of the firmware under QEMU is in tests/test_hil_qemu.py.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from unicyclist.cli import main
from unicyclist.export import cortex_m4
from unicyclist.export.compiled import STRICT_FLAGS, c_compiler
from unicyclist.hil import protocol as P


def test_every_template_is_package_data():
    for name in cortex_m4.TEMPLATE_FILES:
        assert cortex_m4.template_text(name).strip(), name
    # the C enumerations carry the host's codes
    h = cortex_m4.template_text("uc_protocol.h")
    for kind, code in P.TYPES.items():
        assert f"UC_MSG_{kind.upper()} = 0x{code:02X}" in h, kind


DRIVER = r"""
#include <stdio.h>
#include "uc_protocol.h"
int main(void)
{
    uint8_t wire[UC_MAX_WIRE + 1], p[18];
    size_t n, i;
    int c;
    uc_receiver rx;
    uc_frame f;
    printf("%04x\n", uc_crc16((const uint8_t *)"123456789", 9));
    uc_put_f32(p, 0.5f); uc_put_f32(p + 4, -1.25f); uc_put_u32(p + 8, 7u);
    uc_put_u32(p + 12, 900u); p[16] = 1; p[17] = 2;
    n = uc_frame_encode(UC_MSG_COMMAND, 4242u, p, 18, wire);
    for (i = 0; i < n; ++i) printf("%02x", wire[i]);
    printf("\n");
    uc_receiver_init(&rx);
    while ((c = getchar()) != EOF) {
        if (uc_receiver_feed(&rx, (uint8_t)c, &f)) {
            printf("frame %u %lu %lu %g\n", f.type, (unsigned long)f.seq,
                   (unsigned long)f.length, (double)uc_get_f32(f.payload + 36));
        }
    }
    printf("crc %lu malformed %lu\n", (unsigned long)rx.crc_errors, (unsigned long)rx.malformed);
    return 0;
}
"""


@pytest.mark.skipif(c_compiler() is None, reason="no C compiler on this machine")
def test_c_protocol_matches_the_host(tmp_path: Path):
    src = tmp_path / "drv.c"
    src.write_text(DRIVER)
    (tmp_path / "uc_protocol.c").write_text(cortex_m4.template_text("uc_protocol.c"))
    (tmp_path / "uc_protocol.h").write_text(cortex_m4.template_text("uc_protocol.h"))
    exe = tmp_path / "drv"
    flags = [f for f in STRICT_FLAGS if f != "-pedantic"]
    subprocess.run(
        [c_compiler(), *flags, str(src), str(tmp_path / "uc_protocol.c"), "-o", str(exe)],
        check=True,
        cwd=tmp_path,
    )
    names = P.LAYOUTS["sensor"][1]
    good = P.encode("sensor", 9, **{n: 0.0 for n in names[:-1]}, psi_c=1.5)
    bad = bytearray(P.encode("sensor", 10, **{n: 0.0 for n in names}))
    bad[20] ^= 0x10  # a payload byte: the CRC catches it
    stream = b"\x07garbage" + good[3:] + good + bytes(bad) + good[:-8] + b"\x00" + good
    out = subprocess.run([str(exe)], input=stream, capture_output=True, check=True).stdout
    lines = out.decode().splitlines()
    assert lines[0] == "29b1"
    host = P.encode(
        "command", 4242, Gamma_w=0.5, Gamma_t=-1.25, status=7, ticks=900, safety=1, reason=2
    )
    assert bytes.fromhex(lines[1]) == host
    assert lines[2:4] == ["frame 1 9 40 1.5", "frame 1 9 40 1.5"]
    # the same counts as the host's reader: garbage run into a partial frame, the flipped
    # payload byte, the truncated frame
    r = P.FrameReader()
    assert [f.seq for f in r.feed(stream)] == [9, 9]
    assert lines[4] == f"crc {r.crc_errors} malformed {r.malformed}"
    assert r.crc_errors + r.malformed == 3 and r.crc_errors >= 1


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--torque-limit", "inf", "1"], "positive finite"),
        (["--torque-limit", "1", "nan"], "positive finite"),
        (["--torque-limit", "0", "1"], "positive finite"),
        (["--hold-samples", "3"], "only with --target cortex-m4f"),
        (["--target", "cortex-m4f", "--hold-samples", "-1"], "0 to 1000"),
        (["--target", "cortex-m4f", "--deadline-ms", "0"], "1 to 60000"),
    ],
)
def test_export_refuses_bad_options(tmp_path, capsys, argv, message):
    """Issue 30: an infinite torque limit was written as null ("no limit")."""
    out = tmp_path / "fw"
    assert main(["export", "firmware", *argv, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()
