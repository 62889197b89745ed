"""The one exception family of the learning package.

Every refusal of bad input (a wrong dimension, a NaN or infinite value, a
malformed saved state, an invalid hyper-parameter) raises :class:`MRANError`.
It derives from :class:`ValueError`, so callers that only know the standard
library still catch it. A call that raises changes nothing: inputs are
validated before any learned state is touched.
"""

from __future__ import annotations


class MRANError(ValueError):
    """Bad input to an M-RAN network or to the preference memory built on it."""
