from unicyclist.cli import main

raise SystemExit(main())
