"""Build the PRHTS FMUs (``python -m fmu.build``)."""
