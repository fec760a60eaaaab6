"""The FMUs' Python runtime: the slave base class (``slave.py``) and its compiled RK4
(``compiled.py``).  It imports and runs in place, on the installed ``prhts``; each FMU
carries a copy next to its copy of the physics core, imports made relative
(``fmu/bundle.py``)."""
