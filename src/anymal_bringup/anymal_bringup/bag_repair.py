"""`anymal_analyze --repair BAG`: finalize a rosbag2 MCAP bag whose writer never closed it.

A writer that is killed (SIGKILL, power loss) leaves an MCAP file without its summary and
footer, and no metadata.yaml, so no reader opens it. Every complete record on disk is still
good: the repair cuts the file after the last complete record, appends the MCAP DataEnd and
Footer records (a file without summary, which rosbags can scan), then rewrites it with rosbags'
Writer into an indexed file plus metadata.yaml. Only the writer's unflushed chunk is lost (the
recorder flushes about once a second). A complete bag with metadata.yaml is left alone.
"""

from __future__ import annotations

import shutil
import struct
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapReader
from rosbags.typesys import Stores, get_typestore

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


def rewrite_indexed(bag: Path, mcap: Path) -> int:
    """Copy `mcap` (closed, maybe unindexed) into a new indexed bag in place; return messages.

    A scanned MCAP file is only readable in timestamp order, which a recorder that stamps
    sensor messages with their header stamps does not write, so the file is rewritten by
    rosbags' Writer (chunk indexes, summary, metadata.yaml) with the same connections.
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    work = bag / ".repair"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    reader = McapReader(mcap)
    reader.open()
    written = 0
    try:
        with Writer(work / mcap.stem, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            conns = {}
            for c in reader.connections:
                try:
                    rihs01 = c.digest or store.hash_rihs01(c.msgtype)
                except Exception:  # noqa: BLE001 - a type this store lacks: no hash to give
                    rihs01 = "RIHS01_" + "0" * 64
                conns[c.id] = writer.add_connection(
                    c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=rihs01,
                    serialization_format=c.ext.serialization_format,
                    offered_qos_profiles=c.ext.offered_qos_profiles,
                )  # fmt: skip
            for conn, timestamp, data in reader.messages_scan(reader.connections):
                writer.write(conns[conn.id], timestamp, data)
                written += 1
    finally:
        reader.close()
    fresh = work / mcap.stem
    (fresh / mcap.name).replace(mcap)
    (fresh / "metadata.yaml").replace(bag / "metadata.yaml")
    shutil.rmtree(work)
    return written


def repair_bag(bag: str | Path) -> dict[str, object]:
    """Close the bag's MCAP file if needed, index it and (re)write metadata.yaml."""
    bag = Path(bag)
    files = sorted(bag.glob("*.mcap"))
    if len(files) != 1:
        raise ValueError(f"expected one .mcap file in {bag}, found {len(files)}")
    had_metadata = (bag / "metadata.yaml").is_file()
    footer_added = finish_mcap(files[0])
    if not footer_added and had_metadata:
        return {"mcap": str(files[0]), "footer_added": False, "had_metadata": True}
    messages = rewrite_indexed(bag, files[0])
    return {
        "mcap": str(files[0]),
        "footer_added": footer_added,
        "had_metadata": had_metadata,
        "messages": messages,
    }
