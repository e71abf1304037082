"""Benchmarks: speed of the FEM, the contact-law kernels, dem_mini and the LAMMPS plug-in.

Each runs as ``python -m validation.benchmarks.<name>`` and prints medians of interleaved repeats
measured side by side in one run. They import the library; the library never imports them.
"""
