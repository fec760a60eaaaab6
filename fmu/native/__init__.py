"""The native FMUs: C generated from the prhts equations (translate.py, generate.py), the
native back end of the one FMI front end (backend.c; the front end is fmu/export) and their
build (build.py).  docs/native.md."""
