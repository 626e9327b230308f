"""The limits of what one run may ask for, checked before anything runs (docs/guide/faults.md)."""

from __future__ import annotations

__all__ = [
    "MAX_CONFIG_BYTES",
    "MAX_ENSEMBLE",
    "MAX_LIST",
    "MAX_RECORD_SAMPLES",
    "MAX_RUN_SAMPLES",
    "MAX_SEED",
    "MAX_SUBSTEPS",
    "MAX_TRIALS",
    "MAX_YAML_DEPTH",
    "MAX_YAML_VALUES",
    "check_samples",
    "check_seed",
]

MAX_CONFIG_BYTES = 1 << 20
"""Largest YAML input (a config, a batch file, a model section), bytes: 1 MiB."""
MAX_YAML_DEPTH = 32
"""Deepest nesting of lists and mappings in a YAML input (a config needs fewer than ten levels)."""
MAX_YAML_VALUES = 200_000
"""Most values in a YAML input, aliases expanded (a config has a few hundred; a batch file a few thousand)."""
MAX_LIST = 1000
"""Most items of a list in a config (frequencies, rows of a matrix, ...)."""
MAX_RECORD_SAMPLES = 10_000_000
"""Most samples of one record (2.8 h at 1 kHz)."""
MAX_RUN_SAMPLES = 30_000_000
"""Most samples of one run, all records together (8.3 h at 1 kHz; about 3 GB in memory for one axis)."""
MAX_TRIALS = 100_000
"""Most optimizer trials per axis (identification, tuning): a packaged search takes 300; 100 000 take days."""
MAX_ENSEMBLE = 1000
"""Most plants a tuning ensemble may hold (the packaged runs use 6)."""
MAX_SUBSTEPS = 1000
"""Most RK4 sub-steps per sample of the simulated plant (a 150 s sweep of one axis then takes about 90 s)."""
HYSTERESIS_MAX_SPEED = 0.3
"""Fastest stroke speed the simulated plant's Bouc-Wen sub-step allows for, m/s (a 3 mm stroke at 15 Hz is 0.28 m/s)."""
MAX_SEED = 2**32 - 1
"""Largest seed (of the sensor noise, of a sampler): what numpy and optuna's samplers all accept."""


def check_samples(samples: float, what: str, limit: int = MAX_RECORD_SAMPLES) -> None:
    """Refuse a record (or a run) of more than ``limit`` samples, naming what made it long."""
    if not samples <= limit:
        from .errors import ConfigError

        raise ConfigError(f"{what}: {samples:.3g} samples; at most {limit:.3g} are allowed")


def check_seed(seed: int | None, what: str) -> None:
    """Refuse a seed outside 0 .. MAX_SEED, naming the option or argument that gave it."""
    if seed is not None and not 0 <= seed <= MAX_SEED:
        from .errors import ConfigError

        raise ConfigError(f"{what}: {seed}; a seed is an integer from 0 to {MAX_SEED}")
