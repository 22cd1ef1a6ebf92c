"""Trade studies: ``spec`` (the TOML spec and its grid), ``execution`` (workers, Dask),
``run`` (run a spec into a folder, resumably), ``table`` (trade.csv) and ``report`` (HTML).
"""
