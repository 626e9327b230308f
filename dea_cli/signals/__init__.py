"""Signals of the experiments: excitation voltages (eqs. 31, 32), references (eq. 34) and named trajectories,
and what is measured on them (amplitude-frequency response, creep, hysteresis; e_m, e_rms, C_m, C_rms)."""

from __future__ import annotations

from .analysis import amplitude_frequency, creep_drift, cycle_bounds, hysteresis_loop_area, resonances, stroke
from .excitation import (
    changing_sine,
    sample_times,
    shifted_sine,
    sinusoid_reference,
    sinusoid_voltage,
    steps,
    sweep_instantaneous_frequency,
    sweep_voltage,
    tabulated,
    triangle,
)
from .metrics import chattering, contour_errors, cross_coupling_errors, prediction_errors
from .reference import Reference
from .trajectories import TRAJECTORIES, lead_in, trajectory

__all__ = [
    "TRAJECTORIES",
    "Reference",
    "amplitude_frequency",
    "changing_sine",
    "chattering",
    "contour_errors",
    "creep_drift",
    "cross_coupling_errors",
    "cycle_bounds",
    "hysteresis_loop_area",
    "lead_in",
    "prediction_errors",
    "resonances",
    "sample_times",
    "shifted_sine",
    "sinusoid_reference",
    "sinusoid_voltage",
    "steps",
    "stroke",
    "sweep_instantaneous_frequency",
    "sweep_voltage",
    "tabulated",
    "trajectory",
    "triangle",
]
