"""The `dcm-stepping` command line and its subcommands."""
