"""Learning operator preferences: the M-RAN network and the preference memory.

- :class:`MRAN` (``mran.py``): the paper's modified M-RAN, section 3.3.
- :class:`PreferenceMemory` (``preference_memory.py``): the (operator, tool)
  table of section 3.2 with Algorithm 1's ``calc`` and ``train``.
- :class:`MRANError` (``errors.py``): every refusal of bad input.
"""

from app.learning.errors import MRANError
from app.learning.mran import MRAN, Units
from app.learning.preference_memory import PreferenceMemory

__all__ = ["MRAN", "MRANError", "PreferenceMemory", "Units"]
