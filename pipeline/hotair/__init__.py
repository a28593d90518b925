"""Hot-air balloon optimal trajectory planner (Das, Mukherjee & Cameron 2003), DESIGN 6."""

import os

# The planner's linear algebra is on matrices of at most 14 x 14, where OpenBLAS's threads
# only cost: scipy's expm of a 6 x 6 matrix takes 8 ms with two threads on a busy 2-core
# machine, 0.02 ms with one. Effective when this package is imported before numpy (the
# `hotair` command); a value set by the user is kept.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
