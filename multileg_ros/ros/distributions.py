"""Which ROS 2 distribution this runs on, and the bag format its ``ros2 bag`` reads.

The running distribution is the one ``ROS_DISTRO`` names (a ROS install's setup script sets
it); in a virtual environment without it, the one whose ``ros-<distro>-rclpy`` wheel is
installed.
"""

from dataclasses import dataclass
import importlib.metadata
import os

from rosbags.typesys import Stores

DISTRIBUTIONS = ('humble', 'jazzy', 'kilted', 'rolling')


def running_distribution(environ=None):
    """The running distribution's name, or ``None`` when neither source tells."""
    environ = os.environ if environ is None else environ
    name = environ.get('ROS_DISTRO', '').strip().lower()
    if name:
        return name
    for candidate in DISTRIBUTIONS:
        try:
            importlib.metadata.version(f'ros-{candidate}-rclpy')
        except importlib.metadata.PackageNotFoundError:
            continue
        return candidate
    return None


@dataclass(frozen=True)
class BagFormat:
    """What a distribution's ``ros2 bag`` opens.

    Attributes
    ----------
    metadata_version : int
        Version of ``metadata.yaml`` (rosbags writes 8 and 9).
    default_storage : str
        ``mcap`` or ``sqlite3``.
    typestore : rosbags.typesys.Stores
        The message definitions stored with each topic.
    """

    metadata_version: int
    default_storage: str
    typestore: Stores


def bag_format(distribution):
    """The bag format for ``distribution`` (``None``: the newest).

    Humble's rosbag2 decodes ``offered_qos_profiles`` as one YAML string for every metadata
    version from 4 on and has no upper bound on the version, so version 8 (the newest with
    the string) opens there; version 9 holds a list, which Humble cannot decode.  A stock
    Humble ``rosbag2`` brings the sqlite3 storage only (``rosbag2_storage_default_plugins``),
    so sqlite3 is its default.  Jazzy and later read version 9 and MCAP.
    """
    if distribution == 'humble':
        return BagFormat(8, 'sqlite3', Stores.ROS2_HUMBLE)
    if distribution == 'jazzy':
        return BagFormat(9, 'mcap', Stores.ROS2_JAZZY)
    return BagFormat(9, 'mcap', Stores.ROS2_KILTED)
