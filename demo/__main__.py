"""`python -m demo`: the same front door as the `dcm-stepping` command."""

from demo.cli import main

raise SystemExit(main())
