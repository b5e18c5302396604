from agrnav.cli import main

raise SystemExit(main())
