"""The integration step that everything shares.

REFERENCE_STEPS classical RK4 steps per mesh period are the monolithic reference's step
(the Poincaré section falls on a step), the co-simulation's default FMU step, and the
longest internal step an FMU takes (``fmu_ode.max_step``).  Plain Python: the FMUs carry
this file.
"""

REFERENCE_STEPS = 128
