"""The headless subcommands: each module has ``add_parser(subparsers)`` and ``run(args)``.

``eqapp.cli`` builds the one parser from them; handlers return exit codes.
"""
