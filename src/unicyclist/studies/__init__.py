"""Studies made of many runs or of recorded data: sweeps, campaigns, identification."""
