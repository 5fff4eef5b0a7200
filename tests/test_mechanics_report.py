"""The appendix 1 report section (quick settings)."""

from __future__ import annotations

from unicyclist.design.spec import thesis_spec
from unicyclist.params import preset
from unicyclist.report.build import SECTIONS, build_report
from unicyclist.verify.reference import lookup


def test_appendix1_section(tmp_path):
    assert "appendix1" in SECTIONS
    rep = build_report(
        tmp_path, preset("thesis"), thesis_spec(), sections=["appendix1"], quick=True
    )
    (sec,) = rep.sections
    verdicts = {c.id: c.verdict for c in sec.comparisons}
    assert "differs" not in verdicts.values()
    # every misprint of the reference notes is listed with what the derivation gives
    for cid in (
        "appendix1.M12",
        "appendix1.A13_pitch_turntable",
        "appendix1.A13_roll_turntable",
        "appendix1.K22_33",
    ):
        assert verdicts[cid] == "misprint"
    notes = lookup("appendix1.notes")
    text = rep.index.read_text(encoding="utf-8")
    for n in notes:
        assert n[:40].replace("'", "&#x27;") in text or n[:40] in text
    for key in (
        "derived_vs_linear.M",
        "derived_vs_linear.K",
        "derived_vs_linear.B1",
        "kane_longitudinal.A",
        "disc.critical_speed",
        "disc.fall_rate",
    ):
        assert verdicts[f"appendix1.{key}"] == "match"
    assert "\\dot{\\eta}_o" in text  # TeX of the derived matrices
    assert "K(6,6)" in text and "DIFFERS" in text  # the printed -f psi_dot entry
    for f in sec.figures:
        assert (tmp_path / f.path).stat().st_size > 10_000
    assert len(sec.figures) == 4
