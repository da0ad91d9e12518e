"""The interfaces built from msg_defs/compat/ are wire-compatible with the public packages of their names:
the same fields in the same order (so the same CDR bytes) and the same RIHS01 type hash, and the bag type
store knows them."""

import json
import sys
from pathlib import Path

import pytest
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

# The public ackermann_msgs definitions (ros-drivers/ackermann_msgs): field types and names, in order.
PUBLIC_ACKERMANN = {
    "ackermann_msgs/msg/AckermannDrive": "float32 steering_angle\nfloat32 steering_angle_velocity\nfloat32 speed\nfloat32 acceleration\n"
    "float32 jerk\n",
    "ackermann_msgs/msg/AckermannDriveStamped": "std_msgs/Header header\nAckermannDrive drive\n",
}


def built_hash(package: str, name: str) -> str:
    """The RIHS01 hash rosidl generated for the installed type (share/<package>/msg/<name>.json)."""
    description = json.loads((Path(sys.prefix) / "share" / package / "msg" / f"{name}.json").read_text())
    return next(h["hash_string"] for h in description["type_hashes"] if h["type_name"] == f"{package}/msg/{name}")


def test_tf2_msgs_has_the_hash_of_jazzys_tf2_msgs():
    jazzy = get_typestore(Stores.ROS2_JAZZY)  # rosbags' copy of the released Jazzy types
    assert built_hash("tf2_msgs", "TFMessage") == jazzy.hash_rihs01("tf2_msgs/msg/TFMessage")


def test_ackermann_msgs_has_the_hash_of_the_public_definition():
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in PUBLIC_ACKERMANN.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    for name in ("AckermannDrive", "AckermannDriveStamped"):
        assert built_hash("ackermann_msgs", name) == store.hash_rihs01(f"ackermann_msgs/msg/{name}")


@pytest.mark.parametrize("typename", ["ackermann_msgs/msg/AckermannDriveStamped", "tf2_msgs/msg/TFMessage"])
def test_the_bag_type_store_decodes_what_rclpy_serialises(typename):
    from ackermann_msgs.msg import AckermannDriveStamped
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    from hybrid_planner_ros.bag.typestore import project_typestore

    if typename.startswith("ackermann"):
        msg = AckermannDriveStamped()
        msg.header.frame_id, msg.drive.steering_angle, msg.drive.speed, msg.drive.acceleration = "ego/base_link", 0.125, 42.5, -3.25
    else:
        transform = TransformStamped(child_frame_id="ego/base_link")
        transform.header.frame_id, transform.transform.translation.x = "map", 12.5
        msg = TFMessage(transforms=[transform, transform])
    decoded = project_typestore().deserialize_cdr(serialize_message(msg), typename)
    if typename.startswith("ackermann"):
        assert (decoded.header.frame_id, decoded.drive.steering_angle, decoded.drive.speed, decoded.drive.acceleration) == (
            "ego/base_link",
            0.125,
            42.5,
            -3.25,
        )
    else:
        assert [(t.header.frame_id, t.child_frame_id, t.transform.translation.x) for t in decoded.transforms] == [("map", "ego/base_link", 12.5)] * 2
    assert project_typestore().hash_rihs01(typename) == built_hash(*typename.split("/msg/"))
