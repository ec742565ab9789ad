"""The A0 data contract: dataset keys, waypoint labels, a resumable writer and its repair."""

from .contract import (
    ACTION,
    CAMERA_EXTRINSICS,
    CAMERA_INTRINSICS,
    IMAGES_PREFIX,
    STATE,
    TASK,
    WAYPOINTS,
    WAYPOINTS_MASK,
    camera_names,
    image_key,
    original_image_size,
    record_original_image_size,
    validate_waypoints,
    waypoint_features,
)
from .repair import DatasetRepairError, RepairReport, repair_dataset
from .waypoints import (
    single_point_label,
    track_waypoint_labels,
    waypoints_from_track,
)
from .writer import (
    Episode,
    EpisodeError,
    WaypointDatasetWriter,
    WriteSummary,
    load_split,
    split_of,
    write_waypoint_dataset,
)

__all__ = [
    "ACTION",
    "CAMERA_EXTRINSICS",
    "CAMERA_INTRINSICS",
    "IMAGES_PREFIX",
    "STATE",
    "TASK",
    "WAYPOINTS",
    "WAYPOINTS_MASK",
    "DatasetRepairError",
    "Episode",
    "EpisodeError",
    "RepairReport",
    "WaypointDatasetWriter",
    "WriteSummary",
    "camera_names",
    "image_key",
    "load_split",
    "original_image_size",
    "record_original_image_size",
    "repair_dataset",
    "single_point_label",
    "split_of",
    "track_waypoint_labels",
    "validate_waypoints",
    "waypoint_features",
    "waypoints_from_track",
    "write_waypoint_dataset",
]
