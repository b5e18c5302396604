"""`python -m agrnav.cli`, as `agrnav` (and `python -m agrnav`)."""

from agrnav.cli import main

raise SystemExit(main())
