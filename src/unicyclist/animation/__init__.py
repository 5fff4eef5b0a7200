"""3-D animations of simulation runs: geometry, frames, an interactive page and videos.

- :mod:`~unicyclist.animation.geometry`: the drawn bodies from a robot's parameters and
  their poses from the state (pure numpy, checked against the simulated state);
- :mod:`~unicyclist.animation.timeline`: a run resampled into frames at a frame rate and
  playback speed, with the coordinates a plant lacks rebuilt;
- :mod:`~unicyclist.animation.html`: the self-contained interactive page (plotly);
- :mod:`~unicyclist.animation.video`: mp4 and gif (matplotlib frames, imageio-ffmpeg).
"""
