"""labrig: acquisition, DLT calibration and 3D paw tracking for rodent treadmill rigs."""
from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("labrig")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0+unknown"

from labrig import _moved

_moved.install()   # old module paths (labrig.trial, labrig.batch, ...) for one release
