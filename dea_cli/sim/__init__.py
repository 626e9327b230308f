"""The simulated world: the plant (eq. (4) per axis plus what a real DEA adds), the rig's DAC, amplifier and
sensor kernels, and the closed loop compiled end to end. The ``sim`` backend (``dea_cli.backends.sim``) puts it
behind the hardware-abstraction contract.

Pure numpy/numba: nothing here knows of files, configs or the terminal.
"""

from __future__ import annotations

from .plant import PlantArrays, Stepper, simulate_plant, substeps_for

__all__ = ["PlantArrays", "Stepper", "simulate_plant", "substeps_for"]
