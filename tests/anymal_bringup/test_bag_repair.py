"""A bag whose writer was killed before close is repaired and opens with rosbags."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from anymal_bringup.analyze import main
from anymal_bringup.bag_repair import repair_bag

TS = get_typestore(Stores.ROS2_JAZZY)

# Writes 3000 messages of 1 kB (two full 1 MB chunks reach the disk), flushes, writes a few
# more that stay in the unflushed chunk, and dies by SIGKILL before Writer.close().
KILLED_WRITER = textwrap.dedent(
    """
    import os, signal, sys
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    w = Writer(sys.argv[1], version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    conn = w.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
    msg = ts.types["std_msgs/msg/String"](data="x" * 1000)
    raw = bytes(ts.serialize_cdr(msg, "std_msgs/msg/String"))
    for i in range(3000):
        w.write(conn, 1_000_000 * (3000 - i), raw)  # not in time order, like header stamps
    w.storage.bio.flush()
    os.kill(os.getpid(), signal.SIGKILL)
    """
)


def _killed_bag(tmp_path):
    bag = tmp_path / "bag"
    proc = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(bag)], timeout=120)
    assert proc.returncode == -9
    assert not (bag / "metadata.yaml").exists()
    return bag


def test_a_killed_writers_bag_is_repaired_and_opens_with_rosbags(tmp_path):
    bag = _killed_bag(tmp_path)
    done = repair_bag(bag)
    assert done["footer_added"] and not done["had_metadata"]
    with AnyReader([bag], default_typestore=TS) as reader:
        (conn,) = reader.connections
        stamps = [t for _c, t, raw in reader.messages() if reader.deserialize(raw, conn.msgtype)]
    assert conn.topic == "/chatter" and conn.msgcount == len(stamps)
    assert 1000 < len(stamps) < 3000  # the full chunks survived, the unflushed one did not
    assert stamps == sorted(1_000_000 * (3000 - i) for i in range(len(stamps)))
    assert repair_bag(bag)["footer_added"] is False  # idempotent on a closed file


def test_anymal_analyze_repair_flag_and_clear_error_without_it(tmp_path, capsys):
    bag = _killed_bag(tmp_path)
    assert main([str(bag)]) == 1
    assert "try --repair" in capsys.readouterr().err
    assert main([str(bag), "--repair"]) == 1  # repaired, but no joint states to summarize
    err = capsys.readouterr().err
    assert "repaired" in err and "no joint states" in err
    assert (bag / "metadata.yaml").is_file()
