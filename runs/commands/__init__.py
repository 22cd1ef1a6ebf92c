"""The ``satid`` sub-commands: one module per command (``run``, ``config``, ``report``, ...).

Each module has ``add_arguments(parser)`` and ``execute(args) -> int``; the parser
that registers them, their help lines and the entry point are in :mod:`runs.cli`.
"""
