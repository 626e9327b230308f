"""dea: model, identify and control dielectric elastomer actuators (Zou et al., generalized framework)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("dea-cli")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.1.0+src"
