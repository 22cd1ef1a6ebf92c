"""The campaign report rebuilt from a run folder: ``figures`` (one function per figure, each
returning a matplotlib Figure) and ``page`` (reads the folder, writes the PNGs and report.html).
"""
