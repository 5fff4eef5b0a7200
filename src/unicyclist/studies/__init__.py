"""Studies made of many runs or of recorded data: sweeps, Monte Carlo campaigns
(:mod:`unicyclist.studies.campaign`), identification."""
