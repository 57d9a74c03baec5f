"""Reads an MCAP file with Python's `mcap` reader and the ROS 2 decoder of
`mcap-ros2-support` (which parses the file's ros2msg schemas itself), and prints each
decoded message as one JSON line: topic, sequence and the message, each float64 as
{"f64": "<hex of its 8 bytes, big-endian bits>"} so that every bit can be compared."""

import json
import struct
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def plain(value):
    if isinstance(value, bool):
        return value
    if isinstance(value, float):
        return {"f64": struct.pack(">d", value).hex()}
    if isinstance(value, (int, str)):
        return value
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if hasattr(value, "__slots__"):
        return {name: plain(getattr(value, name)) for name in value.__slots__}
    raise TypeError(f"unexpected {type(value)!r}: {value!r}")


def main(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        cdr_topics = [
            c.topic
            for c in reader.get_summary().channels.values()
            if c.message_encoding == "cdr"
        ]
        for schema, channel, message, decoded in reader.iter_decoded_messages(
            topics=cdr_topics, log_time_order=False
        ):
            assert schema.encoding == "ros2msg", schema.encoding
            print(
                json.dumps(
                    {
                        "topic": channel.topic,
                        "schema": schema.name,
                        "sequence": message.sequence,
                        "log_time": message.log_time,
                        "value": plain(decoded),
                    }
                )
            )


if __name__ == "__main__":
    main(sys.argv[1])
