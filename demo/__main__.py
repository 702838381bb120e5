"""`python -m dcm_stepping.demo`: the same front door as the `dcm-stepping` command."""

from dcm_stepping.demo.cli.main import main

raise SystemExit(main())
