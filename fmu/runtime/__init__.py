"""The FMUs' Python runtime: each FMU's declared variables (``spec.py``), the equations the
one FMI front end calls through its Python back end (``equations.py``), their numba
compilation (``compiled.py``) and the PythonFMU slave class the FMUs are built from
(``slave.py``).  It imports and runs in place, on the installed ``prhts``; each FMU carries
a copy next to its copy of the physics core, imports made relative (``fmu/bundle.py``)."""
