"""aafo-bench: a MuJoCo co-simulation testbench for active ankle-foot orthosis controllers."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("aafo-bench")
except PackageNotFoundError:  # running from a checkout that is not installed
    __version__ = "0.0.0+unknown"
