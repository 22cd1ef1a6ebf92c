"""Glue of satid: ``study`` (configs), ``campaign`` (run a study into a ``store`` run folder),
``cli`` + ``commands/``, ``experimenters/`` (plants), ``trade/`` and ``report/``.
"""
