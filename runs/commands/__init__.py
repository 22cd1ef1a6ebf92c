"""The ``satid`` sub-commands: one module per command (``run``, ``config``, ``report``, ...).

Each module has ``HELP``, ``add_arguments(parser)`` and ``execute(args) -> int``; the parser
that registers them and the entry point are in :mod:`runs.cli`.
"""
