"""Firmware: the riding controllers as dependency-free C, generated from their compiled
steps and verified against them.

- :mod:`unicyclist.export.translate`: numba step functions (Python source, via ``ast``)
  into C99, specialised on the controller's constants;
- :mod:`unicyclist.export.runtime`: the firmware step around a controller (sensor
  checks, torque limits, status bits), itself a numba function that is translated;
- :mod:`unicyclist.export.riding`: the riding controllers offered, by name;
- :mod:`unicyclist.export.generate`: the firmware folder (sources, harness, test
  vectors, manifest, README);
- :mod:`unicyclist.export.compiled`: compiling it, the CSV harness, the Cortex-M4F
  cross-compile, and the compiled C as a controller in the simulator (``c:DIR``).
"""
