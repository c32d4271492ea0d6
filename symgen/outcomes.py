"""How a trajectory or a ray ended: the one list of outcomes. The C enum of the
kernels (``SG_OK``, ...) is written from it into every generated header, and the
names reported in ``Result.status`` come from it."""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Outcome(IntEnum):
    """Outcome codes shared by the C kernels and Python (the value is the C code)."""

    OK = 0  #: integrated to the end (or, for a ray, escaped to its last step)
    NEWTON_FAILED = 1  #: an implicit solve did not converge: the state is the last good one
    NON_FINITE = 2  #: a state or derivative became NaN or infinite
    MAX_STEPS = 3  #: a ray used all its steps without meeting anything
    EVENT = 4  #: a ray met an object (which one: ``Result.info["event"]``)

    @property
    def label(self) -> str:
        """The name used in results: "ok", "newton_failed", ..."""
        return self.name.lower()


CANCELLED = "cancelled"  # not traced: the call was interrupted first (code -1)
_NAMES = np.array([CANCELLED] + [o.label for o in Outcome])


#: outcomes that mean a ray or trajectory did not finish as asked (shown in red etc.)
FAILED = (Outcome.NEWTON_FAILED.label, Outcome.NON_FINITE.label, Outcome.MAX_STEPS.label, CANCELLED)


def status_names(codes) -> np.ndarray:
    """Outcome names for an int array of C codes (vectorised: renders have millions)."""
    return _NAMES[np.asarray(codes) + 1]


def c_enum() -> str:
    """The C declaration of the codes, for the generated header."""
    items = ", ".join(f"SG_{o.name} = {o.value}" for o in Outcome)
    return f"enum {{ {items} }};\n"
