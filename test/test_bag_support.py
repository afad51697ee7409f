"""Helpers shared by the bag, recorder and replay tests (no tests here).

Everything read back goes through independent readers: the ``mcap`` library's non-seeking
reader with CRC validation (chunk and data-section CRCs) and ``rosbags``' AnyReader, whose
typestore is built from the definitions stored in the bag.
"""

from pathlib import Path

from geometry_msgs.msg import WrenchStamped
from mcap.reader import NonSeekingReader
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from std_msgs.msg import String

T0 = 1_700_000_000_000_000_000  # ns, an arbitrary epoch time for synthetic bags


def wrench(i, frame='plate'):
    message = WrenchStamped()
    message.header.frame_id = frame
    message.header.stamp.sec = 100 + i
    message.header.stamp.nanosec = 1000 * i
    message.wrench.force.z = 1000.0 + 0.5 * i
    message.wrench.torque.y = -2.25 * i
    return message


def text(i):
    return String(data=f'trigger {i}')


def cdr(message):
    return serialize_message(message)


def mcap_messages(path):
    """(topic, bytes, log_time, publish_time) in file order, every CRC checked."""
    out = []
    with open(path, 'rb') as stream:
        reader = NonSeekingReader(stream, validate_crcs=True)
        for _schema, channel, message in reader.iter_messages():
            out.append((channel.topic, bytes(message.data), message.log_time,
                        message.publish_time))
    return out


def rosbags_messages(bag_dir):
    """(topic, msgtype, decoded message, log_time) read by rosbags' AnyReader."""
    out = []
    with AnyReader([Path(bag_dir)]) as reader:
        for connection, timestamp, raw in reader.messages():
            out.append((connection.topic, connection.msgtype,
                        reader.deserialize(raw, connection.msgtype), timestamp))
    return out


def messages_on_disk(path):
    """Count the messages of the chunks a recorder has written so far (a growing file).

    The file as it is now, read record by record by mcap's own stream reader (CRCs checked)
    up to the first incomplete record: the chunks flushed, not what the process holds.
    """
    from io import BytesIO
    from mcap.records import Message
    from mcap.stream_reader import StreamReader
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return 0
    count = 0
    try:
        for record in StreamReader(BytesIO(data), validate_crcs=True).records:
            count += isinstance(record, Message)
    except Exception:            # noqa: BLE001 - the end of what has been flushed
        pass
    return count
