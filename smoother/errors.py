"""The one exception hierarchy of hydronav.

Every error a user can cause (bad configuration, a broken bag, an unnavigable
mission, an output folder that already exists) is a :class:`HydronavError`
whose message names the file, topic or key and says how to fix it. The CLI
prints such errors as one line and exits with status 1; anything else is a bug.
"""


class HydronavError(Exception):
    """A known problem, explained in one line that names its cause and its fix."""


class ConfigError(HydronavError):
    """A configuration file or value is missing, malformed or out of range."""


class BagError(HydronavError):
    """A bag (or folder of bags) cannot be read or does not hold what is needed."""


class ScenarioError(HydronavError):
    """A simulation scenario or its options are invalid."""


class EstimationError(HydronavError):
    """The data cannot be navigated as asked (e.g. no heading source at all)."""


class OutputError(HydronavError):
    """An output cannot be written (it exists already, or the disk refused it)."""


class MapError(HydronavError):
    """The seabed cannot be mapped as asked: no beam ranges, no trajectory over them, or an
    optional package missing (the ``hydronav[3d]`` extra)."""
