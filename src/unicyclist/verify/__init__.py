"""Published values against computed ones, one module per part of the thesis.

Each module has ``comparisons(params, spec, *, quick=False) ->
list[unicyclist.verify.values.Comparison]``: a pure function (no files, no figures) that
the report and the tests both call. :mod:`~unicyclist.verify.reference` reads the
transcribed published numbers (``verify/data/published.toml``),
:mod:`~unicyclist.verify.values` compares and gives verdicts.

* :mod:`~unicyclist.verify.chapter3`: longitudinal model and controller;
* :mod:`~unicyclist.verify.chapter4`: lateral model and controller;
* :mod:`~unicyclist.verify.appendix1`: equations of motion, rolling disc;
* :mod:`~unicyclist.verify.chapter5`: discrete designs and gain schedule;
* :mod:`~unicyclist.verify.chapter6`: bang-bang controller (on simulated studies).
"""
