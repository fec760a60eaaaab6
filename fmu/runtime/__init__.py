"""The FMUs' Python runtime: the slave base class (``slave.py``), its compiled RK4
(``compiled.py``) and each FMU's declared variables (``spec.py``).  It imports and runs in
place, on the installed ``prhts``; each FMU carries a copy next to its copy of the physics
core, imports made relative (``fmu/bundle.py``)."""
