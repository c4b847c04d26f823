"""commsim: centralised vs decentralised multi-robot sweep coverage under imperfect networks."""

from .engine import Simulation, TrialResult
from .errors import ConfigError
from .runner import run_trial
from .scenario import Faults, NetworkConfig, Scenario

__version__ = "0.1.0"
__all__ = ["ConfigError", "Faults", "NetworkConfig", "Scenario", "Simulation", "TrialResult",
           "run_trial", "__version__"]
