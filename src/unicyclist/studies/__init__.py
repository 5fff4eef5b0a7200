"""Many runs at once: Monte Carlo campaigns (:mod:`unicyclist.studies.campaign`)."""
