"""FMI 2.0 packaging: the three FMUs' interfaces, their build, and the slave helpers.

The slave scripts live in ``fmu_src/``; everything they share is here, so
each script stays a thin adapter over the library.
"""
