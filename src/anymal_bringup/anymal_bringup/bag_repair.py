"""`anymal_analyze --repair BAG`: finalize a rosbag2 MCAP bag whose writer never closed it.

A writer that is killed (SIGKILL, power loss) leaves an MCAP file without its summary and
footer, and no metadata.yaml, so no reader opens it. Every complete record on disk is still
good: the repair cuts the file after the last complete record, appends the MCAP DataEnd and
Footer records (no summary: readers then scan the file, which rosbags does), and writes
metadata.yaml from that scan with rosbags' own QoS serializer. Only the writer's unflushed
chunk is lost (the recorder flushes about once a second).
"""

from __future__ import annotations

import struct
from io import StringIO
from pathlib import Path

from rosbags.interfaces import ConnectionExtRosbag2
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.rosbag2.storage_mcap import McapReader
from ruamel.yaml import YAML

MAGIC = b"\x89MCAP0\r\n"
OP_FOOTER, OP_DATA_END = 0x02, 0x0F
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, body length


def complete_length(data: bytes) -> tuple[int, bool]:
    """(bytes up to the last complete record, whether the file already ends in a footer)."""
    if not data.startswith(MAGIC):
        raise ValueError("not an MCAP file (bad magic)")
    footer_at = len(data) - len(MAGIC) - _RECORD_HEAD.size - 20
    if data.endswith(MAGIC) and footer_at >= len(MAGIC) and data[footer_at] == OP_FOOTER:
        return len(data), True
    pos = len(MAGIC)
    while pos + _RECORD_HEAD.size <= len(data):
        op, size = _RECORD_HEAD.unpack_from(data, pos)
        end = pos + _RECORD_HEAD.size + size
        if end > len(data) or op in (OP_DATA_END, OP_FOOTER):
            break  # a record cut short, or the start of an unfinished summary: cut here
        pos = end
    return pos, False


def finish_mcap(path: Path) -> bool:
    """Cut `path` after its last complete record and close it; False if it was complete."""
    data = path.read_bytes()
    length, complete = complete_length(data)
    if complete:
        return False
    tail = _RECORD_HEAD.pack(OP_DATA_END, 4) + struct.pack("<I", 0)
    tail += _RECORD_HEAD.pack(OP_FOOTER, 20) + struct.pack("<QQI", 0, 0, 0) + MAGIC
    with path.open("r+b") as f:
        f.truncate(length)
        f.seek(length)
        f.write(tail)
    return True


def metadata_yaml(mcap: Path) -> str:
    """rosbag2 (version 9) metadata.yaml text for `mcap`, from a scan of the file."""
    reader = McapReader(mcap)
    reader.open()
    try:
        meta, conns = reader.metadata, reader.connections
        count = meta.message_count
        start = meta.start_time if count else 0
        duration = max(0, meta.duration - 1) if count else 0
        topics = [
            {
                "topic_metadata": {
                    "name": c.topic,
                    "type": c.msgtype,
                    "serialization_format": c.ext.serialization_format,
                    "offered_qos_profiles": dump_qos_v9(c.ext.offered_qos_profiles),
                    "type_description_hash": c.digest,
                },
                "message_count": c.msgcount,
            }
            for c in conns
            if isinstance(c.ext, ConnectionExtRosbag2)
        ]
    finally:
        reader.close()
    info = {
        "version": 9,
        "storage_identifier": "mcap",
        "relative_file_paths": [mcap.name],
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": topics,
        "compression_format": "",
        "compression_mode": "",
        "files": [
            {
                "path": mcap.name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }
        ],
        "custom_data": None,
        "ros_distro": "rosbags",
    }
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    text = StringIO()
    yaml.dump({"rosbag2_bagfile_information": info}, text)
    return text.getvalue()


def repair_bag(bag: str | Path) -> dict[str, object]:
    """Close the bag's MCAP file if needed and (re)write metadata.yaml; return what was done."""
    bag = Path(bag)
    files = sorted(bag.glob("*.mcap"))
    if len(files) != 1:
        raise ValueError(f"expected one .mcap file in {bag}, found {len(files)}")
    footer_added = finish_mcap(files[0])
    meta = bag / "metadata.yaml"
    had_metadata = meta.is_file()
    tmp = meta.with_suffix(".yaml.tmp")
    tmp.write_text(metadata_yaml(files[0]))
    tmp.replace(meta)
    return {"mcap": str(files[0]), "footer_added": footer_added, "had_metadata": had_metadata}
