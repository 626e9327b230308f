"""Hardware-abstraction layer: the ``Rig`` contract every backend implements, its safety layer (``SafeRig``: no
command above a channel's limit or below 0 kV) and its real-time pacing (``PacedRig``). The backends themselves,
and ``open_rig`` that finds one, are ``dea_cli.backends``.
"""

from __future__ import annotations

from .base import Block, Channel, Reading, Rig
from .pacing import PacedRig, RealtimePolicy
from .safety import SafeRig

__all__ = ["Block", "Channel", "PacedRig", "Reading", "RealtimePolicy", "Rig", "SafeRig"]
