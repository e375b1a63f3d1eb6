"""bimanual: human-robot collaborative bimanual manipulation on a virtual iCub.

A human drives the leading (left) arm through a haptic device; the following (right) arm
keeps a ball between the hands under a PD + feed-forward controller whose gains a fuzzy
system tunes online.
"""

from bimanual._cache import configure_numba_cache

__version__ = "0.1.0"

configure_numba_cache()  # before any module imports numba
