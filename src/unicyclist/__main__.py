"""``python -m unicyclist``: the command line (exit statuses in :mod:`unicyclist.cli.exits`)."""

try:
    from unicyclist.cli import main
except KeyboardInterrupt:  # interrupted while the command line was still loading
    raise SystemExit(130) from None

raise SystemExit(main())
