"""Studies over many simulated runs: sweeps, friction maps, comparisons of controllers.

A study builds on the scenarios of :mod:`unicyclist.sim.scenarios` and the batch runner
:mod:`unicyclist.sim.batch`, and returns small named results that the report shows.
"""
