"""Hardware in the loop: the simulator as the plant, the firmware as the controller.

- :mod:`unicyclist.hil.protocol`: the framed serial protocol (COBS, CRC-16, sequence
  numbers) on the host side;
- :mod:`unicyclist.hil.link`: byte links to the firmware (a QEMU process, a serial port);
- :mod:`unicyclist.hil.loop`: the lock-step ride (one sensor frame and one command frame
  per sample) through the simulator's own loop.
"""
