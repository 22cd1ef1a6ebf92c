"""Plants behind the ``Experimenter`` door: ``simulated`` (the Exudyn spacecraft + gyro),
``testbed`` (the reaction-wheel testbed), ``hardware`` (real rigs through files), ``truth``.
"""
