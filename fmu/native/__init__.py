"""The native FMUs: C generated from the prhts equations (translate.py, generate.py), the
shared FMI 2.0 layer (fmi2Functions.c, model.h) and their build (build.py).  docs/native.md."""
