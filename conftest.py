"""Test-wide settings, loaded by pytest before anything is collected.

Quick mode and the headless matplotlib backend are set here so that the package, the
notebooks' kernels (started from this process) and their plots all see them.  An
instructor can still run the notebooks at full scale: ``TWOLINK_EDU_QUICK=0 pytest book``.
"""

import os

os.environ.setdefault("TWOLINK_EDU_QUICK", "1")
os.environ["MPLBACKEND"] = "Agg"
