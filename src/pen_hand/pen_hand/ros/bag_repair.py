"""``pen-hand bag repair``: a bag whose writer crashed made readable again (issue 11).

Why this file is over 300 lines: one verb's steps (find the bag, recover its chunks, rebuild the summary, report), each used only by it.

A recorder killed mid-run (SIGKILL, OOM, a full disk) leaves an MCAP file
without its index, footer and ``metadata.yaml``; neither ``rosbags`` nor
``ros2 bag`` opens it.  Its complete chunks are still there: the recorder
writes one at least every :data:`~pen_hand.ros.bag_writer.FLUSH_PERIOD_S`
(:mod:`pen_hand.ros.bag_writer`).  :func:`repair_bag` reads them in file order
with mcap's stream reader (which needs no index), stops at the first record
that is cut short, and writes the recovered schemas, channels (topic, type,
offered QoS) and messages (raw CDR, receive times kept) into a new bag with
the recorder's own writer settings, which rebuilds the index, the footer and
``metadata.yaml``, as ``ros2 bag reindex`` does for rosbag2's own bags.  The
new bag takes the old one's place; the old one is kept beside it as
``bag.unrepaired`` (nothing is deleted).  A bag that opens already is left as
it is.

With ``summary=True`` the run's ``summary.json`` and ``trajectory.npz`` are
rebuilt from the repaired bag (:func:`pen_hand.ros.bag.trajectory_from_messages`,
the figures :func:`pen_hand.ros.bag.summary_from_bag` gives) where they are
missing; existing ones are kept (the orchestrator's, from its memory, hold
more than the bag).
"""

from __future__ import annotations

import json
import shutil
import struct
from dataclasses import asdict, dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_typestore

from pen_hand.core.diskspace import format_bytes, free_bytes, write_error_line
from pen_hand.ros import bag as bagread
from pen_hand.ros.bag_writer import BAG_VERSION, BagWriter

__all__ = ["BagRepairError", "RepairReport", "find_bag", "bag_opens", "repair_bag"]


class BagRepairError(ValueError):
    """A bag that cannot be repaired, in one line (the CLI exits 2 with it)."""


@dataclass
class RepairReport:
    """What :func:`repair_bag` did.

    ``status``: ``"intact"`` (it opened; nothing rewritten) or ``"repaired"``.
    ``messages`` and ``topics`` (per topic) count the messages of the bag as
    it is now; ``chunks`` the complete chunks recovered; ``dropped_bytes``
    the bytes after them (an unfinished chunk: lost); ``stopped_at`` why the
    scan stopped; ``first_ns``/``last_ns`` the receive times of the first and
    last message recovered; ``original``: where the unrepaired bag was kept;
    ``written``: the summary files rebuilt, ``kept`` those left as they were.
    """

    bag: str
    status: str
    messages: int = 0
    topics: dict[str, int] = field(default_factory=dict)
    chunks: int = 0
    dropped_bytes: int = 0
    stopped_at: str = ""
    first_ns: int | None = None
    last_ns: int | None = None
    original: str | None = None
    written: list[str] = field(default_factory=list)
    kept: list[str] = field(default_factory=list)

    def line(self) -> str:
        """The report in one line."""
        if self.status == "intact":
            head = f"bag {self.bag} is intact ({self.messages} messages); nothing rewritten"
        else:
            span = ((self.last_ns or 0) - (self.first_ns or 0)) * 1e-9
            head = (
                f"bag {self.bag} repaired: {self.messages} messages in {self.chunks} complete chunks "
                f"({span:.2f} s of log time) recovered, {format_bytes(self.dropped_bytes)} after them dropped "
                f"({self.stopped_at}); index, footer and metadata.yaml rebuilt; the original is kept as "
                f"{self.original}"
            )
        if self.written:
            head += "; rebuilt " + ", ".join(self.written)
        if self.kept:
            head += "; kept the existing " + ", ".join(self.kept)
        return head


def find_bag(folder: str | Path) -> tuple[Path, Path]:
    """The bag folder and its one ``.mcap`` file, from a run folder (``<run>/bag``) or a bag folder.

    Raises
    ------
    BagRepairError
        Not a folder, no bag in it, no or several ``.mcap`` files.
    """
    folder = Path(folder)
    if not folder.is_dir():
        what = "does not exist" if not folder.exists() else "is not a folder"
        raise BagRepairError(f"run folder '{folder}' {what}")
    bag = folder / "bag" if (folder / "bag").is_dir() else folder
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise BagRepairError(f"no MCAP bag in '{folder}' (looked for {bag}/*.mcap)")
    if len(files) > 1:
        raise BagRepairError(f"bag '{bag}' holds {len(files)} .mcap files; repair takes a bag of one")
    if not files[0].is_file():
        raise BagRepairError(f"'{files[0]}' is not a file: no MCAP bag in '{folder}'")
    return bag, files[0]


def bag_opens(bag: Path) -> int | None:
    """The message count of a bag ``rosbags`` opens (metadata and index), else None."""
    try:
        with Reader(bag) as reader:
            return int(reader.message_count)
    except Exception:  # rosbags' ReaderError and whatever a damaged index raises
        return None


def _unused(path: Path) -> Path:
    """``path``, or ``path-2``, ``path-3``... the first that does not exist."""
    candidate, n = path, 1
    while candidate.exists():
        n += 1
        candidate = path.with_name(f"{path.name}-{n}")
    return candidate


def _recover_into(mcap: Path, new_bag: Path, report: RepairReport) -> None:
    """Copy every message of the complete chunks of ``mcap`` into a new bag at ``new_bag``."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    try:  # a read error is the bag's, not the copy's (repair_bag reports an OSError as a failed write)
        source = mcap.open("rb")
    except OSError as exc:
        raise BagRepairError(f"cannot read '{mcap}': {exc.strerror or exc}") from None
    with source:
        _copy_chunks(source, mcap, new_bag, report, typestore)


def _copy_chunks(source, mcap: Path, new_bag: Path, report: RepairReport, typestore) -> None:
    """:func:`_recover_into` of the opened ``source``."""
    size = mcap.stat().st_size
    schemas: dict[int, Schema] = {}
    connections: dict = {}
    writer = BagWriter(new_bag, version=BAG_VERSION)
    for key, value in bagread.custom_data(mcap.parent).items():  # kept from a metadata.yaml that survived
        writer.set_custom_data(key, value)
    writer.open()
    good_end = 0
    try:
        fh = source
        reader = StreamReader(fh, emit_chunks=True, record_size_limit=size)
        report.stopped_at = "end of file"
        try:
            for record in reader.records:
                inner = breakup_chunk(record) if isinstance(record, Chunk) else [record]
                for rec in inner:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        schema = schemas.get(rec.schema_id)
                        if schema is None or schema.name not in typestore.fielddefs:
                            raise BagRepairError(
                                f"bag '{mcap}': topic {rec.topic} has a message type this repair does not "
                                f"know ({schema.name if schema else 'no schema'})"
                            )
                        connections[rec.id] = writer.add_connection(
                            rec.topic,
                            schema.name,
                            typestore=typestore,
                            serialization_format=rec.message_encoding,
                            offered_qos_profiles=parse_qos(rec.metadata.get("offered_qos_profiles", "")),
                            # who published the channel's messages (the recorder's sender record) kept
                            channel_metadata={k: v for k, v in rec.metadata.items() if k != "offered_qos_profiles"},
                        )
                    elif isinstance(rec, Message):
                        # the recorder's wall-clock receive time (the MCAP publish time) kept: the summary's
                        # wall_s and receive-time figures come from it
                        writer.write_received(connections[rec.channel_id], rec.log_time, rec.publish_time, rec.data)
                        t = rec.log_time
                        report.first_ns = t if report.first_ns is None else min(report.first_ns, t)
                        report.last_ns = t if report.last_ns is None else max(report.last_ns, t)
                        topic = connections[rec.channel_id].topic
                        report.topics[topic] = report.topics.get(topic, 0) + 1
                        report.messages += 1
                if isinstance(record, Chunk):
                    report.chunks += 1
                if isinstance(record, (DataEnd, Footer)):
                    report.stopped_at = "the end of its data"
                    good_end = fh.tell()
                    break
                good_end = fh.tell()
        except BagRepairError:
            raise
        # a record cut short (struct.error: a cut inside the message indexes after a chunk, or before DataEnd)
        except (McapError, ValueError, KeyError, EOFError, OSError, struct.error) as exc:
            at_end = fh.tell() >= size and good_end == size
            report.stopped_at = (
                "the end of the file: no index or footer"
                if at_end
                else f"a record cut short after byte {good_end}: "
                + ("struct.error" if isinstance(exc, struct.error) else type(exc).__name__)
            )
        report.dropped_bytes = max(0, size - good_end) if report.stopped_at != "the end of its data" else 0
        if not connections:
            raise BagRepairError(f"bag '{mcap}' holds no complete chunk: nothing to recover ({report.stopped_at})")
        writer.close()
    except BaseException:
        if writer.storage is not None:
            writer.close_after_failure()
        raise


def repair_bag(folder: str | Path, *, summary: bool = False, force: bool = False) -> RepairReport:
    """Rebuild the index, footer and ``metadata.yaml`` of a crashed run's bag (see the module docstring).

    Parameters
    ----------
    folder : path-like
        The run folder (its ``bag/``), or a bag folder.
    summary : bool
        Also rebuild ``summary.json`` and ``trajectory.npz`` of the run folder
        from the repaired bag where they are missing.
    force : bool
        Rewrite a bag that opens already (its messages, freshly indexed).

    Returns
    -------
    RepairReport

    Raises
    ------
    BagRepairError
        (a ``ValueError``) nothing to repair from, no room for the copy, or a
        summary asked for without the run's ``config.yaml``; one line.
    """
    bag, mcap = find_bag(folder)
    run = bag.parent if bag == Path(folder) / "bag" else None
    if summary and (run is None or not (run / "config.yaml").is_file()):
        raise BagRepairError(f"--summary needs the run folder's config.yaml ('{folder}' has none)")
    count = bag_opens(bag)
    if count is not None and not force:
        report = RepairReport(bag=str(bag), status="intact", messages=count)
    else:
        need, free = mcap.stat().st_size, free_bytes(bag.parent)
        if free is not None and free < need + 1024 * 1024:
            raise BagRepairError(
                f"no room to repair '{bag}': its copy needs about {format_bytes(need)} and "
                f"{format_bytes(free)} is free on its file system; make room (or copy the run folder elsewhere)"
            )
        work = _unused(bag.parent / ".bag-repair")
        work.mkdir()
        new_bag = work / bag.name
        report = RepairReport(bag=str(bag), status="repaired")
        try:
            _recover_into(mcap, new_bag, report)
        except OSError as exc:
            shutil.rmtree(work, ignore_errors=True)
            raise BagRepairError(f"repair of '{bag}' failed: " + write_error_line(new_bag, exc)) from None
        except BaseException:
            shutil.rmtree(work, ignore_errors=True)
            raise
        original = _unused(bag.with_name(bag.name + ".unrepaired"))
        bag.rename(original)
        new_bag.rename(bag)
        work.rmdir()
        report.original = str(original)
        opened = bag_opens(bag)
        if opened != report.messages:
            raise BagRepairError(f"the repaired bag '{bag}' does not open as written ({opened} messages)")
    if summary and run is not None:
        _rebuild_summary(run, report)
    return report


def _rebuild_summary(run: Path, report: RepairReport) -> None:
    """``summary.json`` and ``trajectory.npz`` from the (repaired) bag, where missing."""
    files = {"summary.json": run / "summary.json", "trajectory.npz": run / "trajectory.npz"}
    missing = [name for name, path in files.items() if not path.exists()]
    failed = _failed_summary(files["summary.json"])
    if failed is not None and "summary.json" not in missing:
        missing.append("summary.json")  # the orchestrator's fallback after a failed summary: no figures to keep
    report.kept = [name for name in files if name not in missing]
    if not missing:
        return
    cfg = bagread.load_run_config(run)
    messages = bagread.read_sourced_messages(run / "bag", receive_times=True)
    try:
        traj, counts, extras = bagread.trajectory_from_messages(messages, cfg)
    except ValueError as exc:  # SampleLoss, a message that does not decode: the bag is whole, its content is not
        raise BagRepairError(f"bag {report.status}, but no summary from it: {exc}") from None
    target = files["trajectory.npz"]
    try:
        if "trajectory.npz" in missing:
            traj.save(target)
            report.written.append("trajectory.npz")
        target = files["summary.json"]
        if "summary.json" in missing:
            foreign = bagread.foreign_counts(run / "bag", extras["foreign"])
            s = bagread.summary_of(traj, counts, extras["outcome"], extras["refused"], foreign, extras["live_changes"])
            s.update(
                {
                    "summary_source": "bag (rosbags), after pen-hand bag repair",
                    "run_complete": "samples" in extras["outcome"],
                    "run_folder": str(run),
                    "bag_repair": asdict(report),
                }
            )
            if failed is not None:
                s["summary_error_before_repair"] = failed
            files["summary.json"].write_text(json.dumps(s, indent=2, default=str) + "\n")
            report.written.append("summary.json")
    except OSError as exc:
        target.unlink(missing_ok=True)
        raise BagRepairError(f"bag {report.status}, but " + write_error_line(target, exc)) from None


def _failed_summary(path: Path) -> str | None:
    """The error of a ``summary.json`` the orchestrator wrote when its summary failed (``summary_error``, no
    figures), or of one that does not read as JSON; None for a summary with figures, or none."""
    try:
        held = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        return f"summary.json unreadable: {type(exc).__name__}: {exc}"
    if isinstance(held, dict) and "summary_error" in held and "q_max" not in held:
        return str(held["summary_error"])
    return None if isinstance(held, dict) else "summary.json is not a JSON object"


def report_json(report: RepairReport) -> str:
    """The report as JSON (``pen-hand bag repair --json``)."""
    return json.dumps(asdict(report), indent=2)
