"""Characterization figures of merit from recorded arrays: amplitude-frequency response, creep, hysteresis."""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["amplitude_frequency", "creep_drift", "cycle_bounds", "hysteresis_loop_area", "resonances", "stroke"]


def stroke(x: np.ndarray) -> float:
    """Peak-to-peak displacement, same units as x."""
    return float(np.max(x) - np.min(x)) if len(x) else float("nan")


def amplitude_frequency(t: np.ndarray, x: np.ndarray, f1: float, f2: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude-frequency response of an eq. (31) sweep (the paper's Fig. 6).

    The record is cut into the excitation's cycles (its phase ``pi t ((f2 - f1) t / T + f1)`` crossing
    multiples of 2 pi); for each cycle but the first (which starts from rest) the amplitude is half the
    peak-to-peak displacement and the frequency is the true instantaneous frequency
    ``(f2 - f1) t / T + f1/2`` at the cycle's middle.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    cycle = np.floor(t * ((f2 - f1) / T * t + f1) / 2.0).astype(np.int64)
    edges = np.concatenate(([0], np.flatnonzero(np.diff(cycle)) + 1))
    freq, amp = [], []
    # the first cycle starts from rest (the actuator has not reached its periodic response): skip it
    for lo, hi in itertools.pairwise(edges[1:]):
        if hi - lo < 4:
            break
        freq.append((f2 - f1) * t[(lo + hi) // 2] / T + f1 / 2)
        amp.append(0.5 * (x[lo:hi].max() - x[lo:hi].min()))
    return np.asarray(freq), np.asarray(amp)


def resonances(freq: np.ndarray, amp: np.ndarray, prominence: float = 0.05) -> np.ndarray:
    """Frequencies of the response's peaks standing out by ``prominence`` of its largest amplitude."""
    if len(amp) < 3:
        return np.array([])
    from scipy.signal import find_peaks  # here: importing scipy.signal costs every command 0.6 s at start

    peaks, _ = find_peaks(amp, prominence=prominence * float(np.max(amp)))
    return np.asarray(freq)[peaks]


def cycle_bounds(n: int, f: float, Ts: float) -> list[tuple[int, int]]:
    """Index ranges of the whole cycles of a sinusoid of frequency f in a record of n samples."""
    per = 1.0 / (f * Ts)
    count = int(n // per)
    return [(int(round(i * per)), int(round((i + 1) * per))) for i in range(count)]


def hysteresis_loop_area(u: np.ndarray, x: np.ndarray, f: float, Ts: float) -> float:
    """Area enclosed by the x-U loop over the last whole cycle (shoelace formula), units of u times x."""
    bounds = cycle_bounds(len(x), f, Ts)
    if not bounds:
        return float("nan")
    lo, hi = bounds[-1]
    uu, xx = np.asarray(u)[lo:hi], np.asarray(x)[lo:hi]
    return float(0.5 * abs(np.dot(uu, np.roll(xx, -1)) - np.dot(xx, np.roll(uu, -1))))


def creep_drift(x: np.ndarray, f: float, Ts: float) -> float:
    """Creep: mean displacement of the last whole cycle minus that of the first, units of x."""
    bounds = cycle_bounds(len(x), f, Ts)
    if len(bounds) < 2:
        return float("nan")
    (a0, a1), (b0, b1) = bounds[0], bounds[-1]
    return float(np.mean(x[b0:b1]) - np.mean(x[a0:a1]))
