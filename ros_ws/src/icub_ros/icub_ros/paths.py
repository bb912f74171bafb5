"""Where the graph's data and the shipped model are: the package's share/ directory.

A colcon install puts data/ and models/ under share/<package>/ (see each setup.py) and they
are found through the ament index, so an install space is self-contained. In the project's
own venv (packages installed editable from the checkout) there is no ament index for them;
then the checkout's own data/ and models/ are used.
"""
from __future__ import annotations

from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

# ros_ws/src/icub_ros/icub_ros/paths.py -> the checkout
CHECKOUT = Path(__file__).resolve().parents[4]

DATASET = 'data/dataset_v1.json'
LEXICON = 'data/lexicon.json'
SHAPE_MODEL = 'data/perception/shape_model.json'
SHIPPED_MODEL = 'models/default.pt'


def share_file(package: str, relative: str) -> Path:
    """share/<package>/<relative> of an installed package, else <checkout>/<relative>."""
    try:
        installed = Path(get_package_share_directory(package)) / relative
    except (PackageNotFoundError, ValueError, OSError):  # OSError: no AMENT_PREFIX_PATH at all
        installed = None
    if installed is not None and installed.exists():
        return installed
    return CHECKOUT / relative
