"""The standard ROS 2 message definitions that ingest reads, in the concatenated form MCAP stores.

A ROS 2 MCAP schema is the ``.msg`` text of the type followed by every nested type, each after a
line of ``=`` and ``MSG: pkg/Type``. The texts below are the upstream Humble definitions (comments
dropped). Ingest itself decodes with the schema that each log carries; these are for writing test
logs and for anything that must produce logs the same way ``ros2 bag record`` would.
"""
from __future__ import annotations

_SEP = "=" * 80

_BASE: dict[str, str] = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id",
    "std_msgs/String": "string data",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1",
    "geometry_msgs/Pose": "Point position\nQuaternion orientation",
    "geometry_msgs/PoseWithCovariance": "Pose pose\nfloat64[36] covariance",
    "geometry_msgs/Transform": "Vector3 translation\nQuaternion rotation",
    "geometry_msgs/TransformStamped": "std_msgs/Header header\nstring child_frame_id\nTransform transform",
    "tf2_msgs/TFMessage": "geometry_msgs/TransformStamped[] transforms",
    "sensor_msgs/JointState": ("std_msgs/Header header\nstring[] name\nfloat64[] position\n"
                               "float64[] velocity\nfloat64[] effort"),
    "sensor_msgs/RegionOfInterest": ("uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\n"
                                     "bool do_rectify"),
    "sensor_msgs/CameraInfo": ("std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\n"
                               "float64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\n"
                               "uint32 binning_y\nRegionOfInterest roi"),
    "sensor_msgs/Image": ("std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n"
                          "uint8 is_bigendian\nuint32 step\nuint8[] data"),
    "sensor_msgs/CompressedImage": "std_msgs/Header header\nstring format\nuint8[] data",
    "vision_msgs/Point2D": "float64 x\nfloat64 y",
    "vision_msgs/Pose2D": "vision_msgs/Point2D position\nfloat64 theta",
    "vision_msgs/BoundingBox2D": "vision_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y",
    "vision_msgs/BoundingBox3D": "geometry_msgs/Pose center\ngeometry_msgs/Vector3 size",
    "vision_msgs/ObjectHypothesis": "string class_id\nfloat64 score",
    "vision_msgs/ObjectHypothesisWithPose": ("ObjectHypothesis hypothesis\n"
                                             "geometry_msgs/PoseWithCovariance pose"),
    "vision_msgs/Detection2D": ("std_msgs/Header header\nObjectHypothesisWithPose[] results\n"
                                "BoundingBox2D bbox\nstring id"),
    "vision_msgs/Detection2DArray": "std_msgs/Header header\nDetection2D[] detections",
    "vision_msgs/Detection3D": ("std_msgs/Header header\nObjectHypothesisWithPose[] results\n"
                                "BoundingBox3D bbox\nstring id"),
    "vision_msgs/Detection3DArray": "std_msgs/Header header\nDetection3D[] detections",
}

# Which types each type uses directly (a relative name resolves within the same package).
_DEPENDS: dict[str, list[str]] = {}
for _name, _text in _BASE.items():
    _pkg = _name.split("/")[0]
    deps = []
    for _line in _text.splitlines():
        _type = _line.split()[0].split("[")[0]
        if _type[0].isupper() or "/" in _type:
            deps.append(_type if "/" in _type else f"{_pkg}/{_type}")
    _DEPENDS[_name] = deps


def _closure(name: str) -> list[str]:
    seen: list[str] = []

    def visit(n: str) -> None:
        for dep in _DEPENDS[n]:
            if dep not in seen:
                seen.append(dep)
                visit(dep)

    visit(name)
    return seen


def schema_text(ros_type: str) -> str:
    """The MCAP ``ros2msg`` schema text for ``pkg/msg/Type`` (or ``pkg/Type``)."""
    short = ros_type.replace("/msg/", "/")
    if short not in _BASE:
        raise KeyError(f"no message definition for {ros_type}")
    parts = [_BASE[short]]
    for dep in _closure(short):
        parts.append(f"{_SEP}\nMSG: {dep}\n{_BASE[dep]}")
    return "\n".join(parts) + "\n"


TYPES = sorted(n.replace("/", "/msg/") for n in _BASE)
