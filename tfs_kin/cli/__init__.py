"""Command-line interface (console script ``tfs-kin``); one module per subcommand."""
