"""hfpc: the hybrid force/position controller of the paper, in MuJoCo and on the paper's ideal plant."""

from hfpc.errors import ConfigError, EpisodeError, HfpcError

__version__ = "0.1.0"

__all__ = ["ConfigError", "EpisodeError", "HfpcError", "__version__"]
