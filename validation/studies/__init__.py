"""Studies: the scripts that made and checked the FEM reference dataset and the LAMMPS agreement.

Each runs as ``python -m validation.studies.<name>`` (its docstring says what it prints and how
long it takes). They import the validation library; the library never imports them.
"""
