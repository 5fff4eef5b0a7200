"""Studies made of many runs or of recorded data: sweeps, friction maps, comparisons of
controllers, Monte Carlo campaigns (:mod:`unicyclist.studies.campaign`), identification
from logs.

A study builds on the scenarios of :mod:`unicyclist.sim.scenarios` and the batch runner
:mod:`unicyclist.sim.batch` (or on recorded logs), and returns small named results that
the report shows.
"""
