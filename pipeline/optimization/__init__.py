"""Free-lift optimisation (Morani et al. 2009 Sec. III): the method, below the stages.

``flights`` (the kernel on arrays: DayPlan, optimize_days), ``plan`` (DayPlan from the
configuration), ``blocks`` (days in blocks through dask, inputs opened once per block),
``tables`` (decisions.csv rows and optimize.nc).
"""
