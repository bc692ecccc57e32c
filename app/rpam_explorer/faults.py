"""The fault-injection test hook (issue 6): make one session's change fail on purpose.

``RPAM_FAULT_INJECT=<stage>:<phi>[,<stage>:<phi>...]`` makes a session whose φ equals <phi>
raise inside the solve (stage ``explore``) or after it, where Panel's own callback machinery
gets the exception (stage ``publish``). Unset in every real deployment; a malformed value is
ignored.
"""

from __future__ import annotations

import os

FAULT_ENV = "RPAM_FAULT_INJECT"


def read_fault(text):
    """{phi: stage} from the RPAM_FAULT_INJECT value."""
    out = {}
    for item in (text or "").split(","):
        try:
            stage, phi = item.split(":")
            if stage.strip() in ("explore", "publish"):
                out[float(phi)] = stage.strip()
        except ValueError:
            continue
    return out


FAULT = read_fault(os.environ.get(FAULT_ENV))


class InjectedFault(RuntimeError):
    """Raised by the RPAM_FAULT_INJECT test hook."""


def maybe_fault(stage, phi):
    if FAULT and FAULT.get(phi) == stage:
        raise InjectedFault(f"{FAULT_ENV}: fault injected at the {stage} stage for phi = {phi:g}")
