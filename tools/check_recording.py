#!/usr/bin/env python3
"""Check a uwbsim MCAP recording (`uwbsim run ... --out FILE.mcap`) with the official readers.

Usage:
    python tools/check_recording.py FILE.mcap [--expect-topics T ...]
        [--layout foxglove/uwbsim-layout.json] [--strict] [--lenient]

Exit status: 0 if every check passed (warnings allowed), 1 if any check failed, 2 if the file or
the layout could not be checked at all (missing file, missing Python package, checker bug).

* Container: the file is a complete MCAP (magic at both ends, DataEnd, footer, summary with a
  Statistics record and chunk indexes). A linear pass over every record validates chunk CRCs and
  the data-section CRC; the indexed reader (`mcap.reader.make_reader`) must reach the same
  messages per channel; summary schemas/channels and the metadata index must match the data
  section; Statistics must match the messages read (per channel, time range, counts).
* Every message decodes: protobuf with `mcap_protobuf.decoder.DecoderFactory` from the
  FileDescriptorSet in the file, leaving no unknown fields; JSON with `json.loads`, validated with
  `jsonschema` against the channel's JSON Schema (encoding `jsonschema`, required).
* Foxglove types: the uwbsim topics carry `foxglove.FrameTransforms`, `foxglove.SceneUpdate` and
  `foxglove.PoseInFrame`; each file schema must agree with `foxglove_schemas_protobuf` (field
  names, numbers, types) and every message is also decoded with the package's class (e.g.
  `FrameTransforms.FromString(data)`) and must re-encode identically.
* Timing: log_time == publish_time; log_time non-decreasing per channel in file order; transform
  timestamps == log_time (Foxglove buffers transforms by them); other message stamps likewise
  (a warning where Foxglove does not use them for placement).
* Topics: the expected topics exist (globs allowed; default: /tf, /scene/static, /scene/dynamic,
  /scene/links, /truth/tag, /uwb/ranges, /metrics/error and at least one /estimate/*), one channel
  each, with the expected schema; /scene/static has exactly one message, at the start; the
  per-update topics have one message per update.
* Metadata: `uwbsim` (version, command_line, seed, world_file, world_text, duration_s),
  `uwbsim.localizer` (anchors_json, tag_height_m, calibration_json, estimators), and
  complete == "true" in `uwbsim` or in `uwbsim.end` (with updates == planned_updates).
* What Foxglove needs to draw it: frame ids known to /tf (one tree, no re-parenting), unit
  quaternions, colours with alpha > 0, non-degenerate primitives, vanished entities deleted or
  expired, JSON Schemas inside the subset Foxglove turns into message-path datatypes, and (with
  --layout) every topic, frame and message path the layout uses resolving in the recording.

Findings that depend on Foxglove version details are warnings. --strict turns every warning into a
failure; --lenient turns the Foxglove rendering failures into warnings.
Prints one line per topic (topic, schema, message count), the findings, and a verdict line.
"""

from __future__ import annotations

import argparse
import fnmatch
import importlib
import json
import math
import os
import re
import sys
from collections import Counter, defaultdict
from typing import Any, Callable, Dict, List, Optional, Tuple

try:
    import jsonschema
    from google.protobuf import descriptor_pb2
    from google.protobuf import unknown_fields as pb_unknown_fields
    from mcap.reader import make_reader
    from mcap.records import Channel, DataEnd, Footer, Header, Message, Metadata, Schema
    from mcap.records import Statistics
    from mcap.stream_reader import StreamReader
    from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory

    import foxglove_schemas_protobuf  # noqa: F401  (imported for the cross-check below)
except ImportError as exc:  # pragma: no cover - environment problem
    sys.stderr.write(
        f"check_recording: missing Python package ({exc}).\n"
        "Install the pinned set: pip install -r tools/requirements-check.txt\n"
    )
    sys.exit(2)

DEFAULT_TOPICS = [
    "/tf",
    "/scene/static",
    "/scene/dynamic",
    "/scene/links",
    "/truth/tag",
    "/uwb/ranges",
    "/metrics/error",
    "/estimate/*",
]

# Topic pattern -> (schema encoding, schema name or None for "any", message encoding).
EXPECTED_SCHEMAS = [
    ("/tf", "protobuf", "foxglove.FrameTransforms", "protobuf"),
    ("/scene/*", "protobuf", "foxglove.SceneUpdate", "protobuf"),
    ("/estimate/*", "protobuf", "foxglove.PoseInFrame", "protobuf"),
    ("/truth/*", "protobuf", "foxglove.PoseInFrame", "protobuf"),
    ("/uwb/ranges", "jsonschema", None, "json"),
    ("/uwb/cir", "jsonschema", None, "json"),
    ("/metrics/error", "jsonschema", None, "json"),
    ("/robot/odometry", "jsonschema", None, "json"),
    ("/follow/setpoint", "protobuf", "foxglove.PoseInFrame", "protobuf"),
    ("/follow/robot", "protobuf", "foxglove.PoseInFrame", "protobuf"),
    ("/follow/command", "jsonschema", None, "json"),
    ("/follow/metrics", "jsonschema", None, "json"),
]

# Topics a recording has only in some runs (a following robot's, a run with --cir): the layout may
# name them, and a
# recording without them shows those panels empty.
OPTIONAL_LAYOUT_TOPICS = ("/follow/", "/uwb/cir")

# One message per simulation update on each of these.
PER_UPDATE_TOPICS = ["/tf", "/scene/dynamic", "/scene/links", "/truth/tag", "/uwb/ranges",
                     "/metrics/error"]

UWBSIM_META_KEYS = ["version", "command_line", "seed", "world_file", "world_text", "duration_s"]
# "complete" == "true" must be in `uwbsim` or in `uwbsim.end` (a record written when the run ends,
# with updates / planned_updates / last_update_s).
END_META = "uwbsim.end"
LOCALIZER_META_KEYS = ["anchors_json", "tag_height_m", "calibration_json", "estimators"]

# Link classes in the spec; "body_blocked" is what the recorder writes for "body".
LINK_CLASSES = {"los", "soft_nlos", "body", "body_blocked", "diffracted", "hard_nlos", "lost"}
ERROR_GROUPS = {"all_los", "any_nlos", "other"}
LAYOUT_METHODS = ["ls", "rwls", "mhb", "proposed"]  # plotted by foxglove/uwbsim-layout.json
LAYOUT_ANCHORS = 4  # /uwb/ranges.anchors[0..3].class in the State Transitions panel

QUAT_TOL = 1e-3
MAX_SAMPLES = 5  # findings of one kind printed before "... and N more"


# --------------------------------------------------------------------------------------------
# Findings
# --------------------------------------------------------------------------------------------


class Report:
    """Collects failures and warnings, grouped by kind so a systematic fault prints once."""

    def __init__(self, strict: bool, lenient: bool) -> None:
        self.strict = strict
        self.lenient = lenient
        self._items: Dict[Tuple[str, str], List[str]] = {}
        self._order: List[Tuple[str, str]] = []

    def _add(self, level: str, kind: str, msg: str) -> None:
        key = (level, kind)
        if key not in self._items:
            self._items[key] = []
            self._order.append(key)
        self._items[key].append(msg)

    def fail(self, kind: str, msg: str) -> None:
        self._add("FAIL", kind, msg)

    def warn(self, kind: str, msg: str) -> None:
        self._add("FAIL" if self.strict else "WARN", kind, msg)

    def render(self, kind: str, msg: str) -> None:
        """A finding about what Foxglove will (not) draw: a failure unless --lenient."""
        if self.lenient:
            self.warn(kind, msg)
        else:
            self.fail(kind, msg)

    def count(self, level: str) -> int:
        return sum(len(v) for (lv, _), v in self._items.items() if lv == level)

    def print(self, out) -> None:
        for level in ("FAIL", "WARN"):
            for key in self._order:
                if key[0] != level:
                    continue
                msgs = self._items[key]
                for m in msgs[:MAX_SAMPLES]:
                    out.write(f"{level} [{key[1]}] {m}\n")
                if len(msgs) > MAX_SAMPLES:
                    more = len(msgs) - MAX_SAMPLES
                    out.write(f"{level} [{key[1]}] ... and {more} more like it\n")


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def stamp_ns(ts_msg: Any) -> int:
    return ts_msg.seconds * 1_000_000_000 + ts_msg.nanos


def fmt_ns(ns: int) -> str:
    return f"{ns / 1e9:.3f}s"


def unknown_field_paths(msg: Any, path: str = "") -> List[str]:
    """Paths of sub-messages carrying unknown fields (fields the schema does not declare)."""
    found = []
    if len(pb_unknown_fields.UnknownFieldSet(msg)) > 0:
        found.append(path or "<root>")
    for fd, value in msg.ListFields():
        if fd.message_type is None:
            continue
        if fd.message_type.GetOptions().map_entry:
            items = value.values() if fd.message_type.fields_by_name["value"].message_type else []
            for i, v in enumerate(items):
                found += unknown_field_paths(v, f"{path}.{fd.name}[{i}]")
        elif is_repeated(fd):
            for i, v in enumerate(value):
                found += unknown_field_paths(v, f"{path}.{fd.name}[{i}]")
        else:
            found += unknown_field_paths(value, f"{path}.{fd.name}")
    return found


def is_repeated(fd: Any) -> bool:
    """FieldDescriptor.is_repeated (protobuf >= 5.27) with the older `label` as fallback."""
    rep = getattr(fd, "is_repeated", None)
    if rep is not None:
        return bool(rep)
    return fd.label == fd.LABEL_REPEATED


class InternalError(Exception):
    """A bug in this checker (as opposed to a finding about the file)."""


_PATH_TOKEN = re.compile(r"\.([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def parse_field_path(rest: str) -> Optional[List[Any]]:
    """'.a.b[0].c' -> ['a', 'b', 0, 'c']; None for syntax this checker does not evaluate
    (slices, filters, variables)."""
    out: List[Any] = []
    pos = 0
    while pos < len(rest):
        m = _PATH_TOKEN.match(rest, pos)
        if m is None:
            return None
        out.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
    return out


def resolve_field_path(doc: Any, fields: List[Any]) -> Tuple[bool, Any]:
    """(found, value) of a parsed field path in a decoded JSON message."""
    cur = doc
    for f in fields:
        if isinstance(f, int):
            if not isinstance(cur, list) or f >= len(cur):
                return False, None
            cur = cur[f]
        else:
            if not isinstance(cur, dict) or f not in cur:
                return False, None
            cur = cur[f]
    return True, cur


def layout_message_paths(layout: Dict[str, Any]) -> List[Tuple[str, str, str]]:
    """(panel id, kind, message path or topic) for every data reference in a Foxglove layout:
    kind is 'plot', 'state', 'table', 'raw', '3d-topic' or '3d-frame'."""
    refs: List[Tuple[str, str, str]] = []
    for pid, cfg in (layout.get("configById") or {}).items():
        if not isinstance(cfg, dict):
            continue
        ptype = pid.split("!", 1)[0]
        if ptype == "Plot":
            refs += [(pid, "plot", p.get("value", "")) for p in cfg.get("paths", [])
                     if p.get("enabled", True)]
        elif ptype == "StateTransitions":
            refs += [(pid, "state", p.get("value", "")) for p in cfg.get("paths", [])]
        elif ptype == "Table" and cfg.get("topicPath"):
            refs.append((pid, "table", cfg["topicPath"]))
        elif ptype == "RawMessages" and cfg.get("topicPath"):
            refs.append((pid, "raw", cfg["topicPath"]))
        elif ptype == "3D":
            refs += [(pid, "3d-topic", t) for t, ts in (cfg.get("topics") or {}).items()
                     if isinstance(ts, dict) and ts.get("visible", False)]
            if cfg.get("followTf"):
                refs.append((pid, "3d-frame", cfg["followTf"]))
    return refs


def topic_matches(topic: str, pattern: str) -> bool:
    return fnmatch.fnmatchcase(topic, pattern)


# --------------------------------------------------------------------------------------------
# Foxglove JSON-Schema subset
# --------------------------------------------------------------------------------------------


def foxglove_json_schema_problems(schema: Any) -> List[str]:
    """Mirror of the JSON-Schema subset Foxglove's MCAP loader turns into datatypes (its
    `parseJsonSchema`): every object needs "type": "object" and "properties"; every field one
    "type" string among boolean/string/number/integer/object/array (arrays need "items" with one
    such type); "oneOf" only as a list of numeric "const" (an enum). Internal "$ref"s are
    resolved as current Foxglove does. A field outside this subset can make Foxglove reject the
    channel's schema, so paths through it cannot be plotted."""
    problems: List[str] = []

    def resolve(node: Any, depth: int = 0) -> Any:
        while isinstance(node, dict) and "$ref" in node and depth < 32:
            ref = node["$ref"]
            if not isinstance(ref, str) or not ref.startswith("#/"):
                problems.append(f"external or malformed $ref {ref!r} (only internal refs work)")
                return {}
            target: Any = schema
            for part in ref[2:].split("/"):
                part = part.replace("~1", "/").replace("~0", "~")
                if not isinstance(target, dict) or part not in target:
                    problems.append(f"$ref {ref!r} does not resolve")
                    return {}
                target = target[part]
            node = target
            depth += 1
        return node

    def obj(node: Any, path: str, depth: int = 0) -> None:
        node = resolve(node)
        if depth > 32:
            return
        if not isinstance(node, dict) or node.get("type") != "object":
            got = node.get("type") if isinstance(node, dict) else node
            problems.append(f"{path or '<root>'}: needs \"type\": \"object\" "
                            f"(got {json.dumps(got)})")
            return
        props = node.get("properties")
        if not isinstance(props, dict):
            problems.append(f"{path or '<root>'}: object without \"properties\"")
            return
        for name, field in props.items():
            fpath = f"{path}.{name}" if path else name
            field = resolve(field)
            if not isinstance(field, dict):
                problems.append(f"{fpath}: schema is not an object")
                continue
            if isinstance(field.get("oneOf"), list):
                if not all(isinstance(a, dict) and is_number(a.get("const"))
                           for a in field["oneOf"]):
                    problems.append(f"{fpath}: oneOf is only understood as numeric consts")
                continue
            ftype = field.get("type")
            if ftype in ("boolean", "string", "number", "integer"):
                continue
            if ftype == "object":
                obj(field, fpath, depth + 1)
            elif ftype == "array":
                items = resolve(field.get("items"))
                itype = items.get("type") if isinstance(items, dict) else None
                if itype == "object":
                    obj(items, fpath + "[]", depth + 1)
                elif itype not in ("boolean", "string", "number", "integer"):
                    problems.append(f"{fpath}[]: unsupported array item type {json.dumps(itype)}")
            else:
                problems.append(f"{fpath}: unsupported \"type\" {json.dumps(ftype)}"
                                + (" (a nullable type array; Foxglove's parser wants one type)"
                                   if isinstance(ftype, list) else ""))

    obj(schema, "")
    return problems


# --------------------------------------------------------------------------------------------
# The checker
# --------------------------------------------------------------------------------------------


class ChannelStats:
    def __init__(self, channel: Channel, schema: Optional[Schema]) -> None:
        self.channel = channel
        self.schema = schema
        self.count = 0
        self.decoded = 0
        self.last_log_time: Optional[int] = None
        self.first_log_time: Optional[int] = None
        self.log_times: List[int] = []


class Checker:
    def __init__(self, path: str, expect_topics: List[str], report: Report,
                 layout: Optional[Dict[str, Any]] = None, layout_name: str = "") -> None:
        self.path = path
        self.layout_refs = layout_message_paths(layout) if layout else []
        self.layout_name = layout_name
        # topic -> [(ref index, parsed fields)] for JSON paths, filled once channels are known
        self.layout_json: Dict[str, List[Tuple[int, List[Any]]]] = {}
        self.layout_hits: Counter = Counter()  # ref index -> messages where the path resolves
        self.layout_good: Counter = Counter()  # ref index -> ... to a value the panel can use
        self.expect_topics = expect_topics
        self.r = report
        self.schemas: Dict[int, Schema] = {}
        self.channels: Dict[int, Channel] = {}
        self.stats: Dict[int, ChannelStats] = {}
        self.metadata: Dict[str, List[Dict[str, str]]] = defaultdict(list)
        self.linear_counts: Counter = Counter()
        self.linear_total = 0
        self.statistics: Optional[Statistics] = None
        self.pb_factory = ProtobufDecoderFactory()
        self.decoders: Dict[int, Optional[Callable[[bytes], Any]]] = {}
        self.fox_classes: Dict[int, Optional[type]] = {}
        self.json_validators: Dict[int, Any] = {}
        # Content state
        self.tf_parent: Dict[str, str] = {}
        self.tf_frames: set = set()
        self.frame_uses: List[Tuple[str, str, int]] = []  # (topic, frame_id, log_time)
        self.scene_prev: Dict[str, Dict[str, Tuple[int, int]]] = {}  # topic -> live entities
        self.json_first: Dict[str, Any] = {}
        self.layout_values: Counter = Counter()  # layout message path -> messages with a number
        self.unknown_classes: set = set()
        self.stamp_warned: set = set()

    # ---- pass 1: linear, every record, CRCs -------------------------------------------------

    def linear_pass(self) -> bool:
        """Read every record in file order with CRC validation. Returns False if the file could
        not be read to the end (truncated or corrupt container)."""
        seen_footer = False
        seen_data_end = False
        try:
            with open(self.path, "rb") as f:
                reader = StreamReader(f, validate_crcs=True)
                for rec in reader.records:
                    if isinstance(rec, Header):
                        self.header = rec
                    elif isinstance(rec, Schema):
                        self.schemas.setdefault(rec.id, rec)
                    elif isinstance(rec, Channel):
                        self.channels.setdefault(rec.id, rec)
                    elif isinstance(rec, Message):
                        self.linear_total += 1
                        self.linear_counts[rec.channel_id] += 1
                        try:
                            self.on_message(rec)
                        except Exception as exc:  # noqa: BLE001
                            raise InternalError(exc) from exc
                    elif isinstance(rec, Metadata):
                        self.metadata[rec.name].append(dict(rec.metadata))
                    elif isinstance(rec, Statistics):
                        self.statistics = rec
                    elif isinstance(rec, DataEnd):
                        seen_data_end = True
                    elif isinstance(rec, Footer):
                        seen_footer = True
        except InternalError:
            raise
        except Exception as exc:  # noqa: BLE001 - any reader error is a finding
            self.r.fail("container", f"reading records in file order failed after "
                        f"{self.linear_total} messages: {type(exc).__name__}: {exc} "
                        "(truncated or corrupt file; was the recording interrupted?)")
            return False
        if not seen_data_end:
            self.r.fail("container", "no DataEnd record")
        if not seen_footer:
            self.r.fail("container", "no Footer record")
        return True

    # ---- per message ------------------------------------------------------------------------

    def on_message(self, m: Message) -> None:
        ch = self.channels.get(m.channel_id)
        if ch is None:
            self.r.fail("container", f"message on unknown channel id {m.channel_id}")
            return
        st = self.stats.get(ch.id)
        if st is None:
            st = self.stats[ch.id] = ChannelStats(ch, self.schemas.get(ch.schema_id))
        st.count += 1
        if m.log_time != m.publish_time:
            self.r.fail("time", f"{ch.topic}: log_time {m.log_time} != publish_time "
                        f"{m.publish_time}")
        if st.last_log_time is not None and m.log_time < st.last_log_time:
            self.r.fail("time", f"{ch.topic}: log_time goes backwards "
                        f"({st.last_log_time} -> {m.log_time}) in file order")
        st.last_log_time = m.log_time if st.last_log_time is None else max(st.last_log_time,
                                                                             m.log_time)
        if st.first_log_time is None:
            st.first_log_time = m.log_time
        st.log_times.append(m.log_time)

        if ch.message_encoding == "protobuf":
            self.decode_protobuf(st, m)
        elif ch.message_encoding == "json":
            self.decode_json(st, m)
        else:
            self.r.fail("decode", f"{ch.topic}: unsupported message encoding "
                        f"{ch.message_encoding!r}")

    def decode_protobuf(self, st: ChannelStats, m: Message) -> None:
        ch, schema = st.channel, st.schema
        if ch.id not in self.decoders:
            self.decoders[ch.id] = None
            if schema is None:
                self.r.fail("decode", f"{ch.topic}: protobuf channel without a schema")
            elif schema.encoding != "protobuf":
                self.r.fail("decode", f"{ch.topic}: protobuf messages with schema encoding "
                            f"{schema.encoding!r}")
            else:
                try:
                    self.decoders[ch.id] = self.pb_factory.decoder_for(ch.message_encoding, schema)
                except Exception as exc:  # noqa: BLE001
                    self.r.fail("decode", f"{ch.topic}: schema {schema.name!r} does not load as a "
                                f"FileDescriptorSet: {type(exc).__name__}: {exc}")
                self.fox_classes[ch.id] = self.foxglove_class(ch, schema)
        decoder = self.decoders[ch.id]
        if decoder is None:
            return
        try:
            msg = decoder(m.data)
        except Exception as exc:  # noqa: BLE001 - DecodeError and anything else
            self.r.fail("decode", f"{ch.topic} @ {fmt_ns(m.log_time)}: protobuf decode failed: "
                        f"{type(exc).__name__}: {exc}")
            return
        unknown = unknown_field_paths(msg)
        if unknown:
            self.r.fail("decode", f"{ch.topic} @ {fmt_ns(m.log_time)}: bytes not covered by the "
                        f"schema (unknown fields at {', '.join(unknown[:3])})")
            return
        if msg.DESCRIPTOR.full_name != schema.name:
            self.r.fail("decode", f"{ch.topic}: decoded type {msg.DESCRIPTOR.full_name} != schema "
                        f"name {schema.name}")
        st.decoded += 1
        self.cross_check_foxglove(st, m, msg)
        self.check_protobuf_content(ch.topic, schema.name, msg, m.log_time)

    def foxglove_class(self, ch: Channel, schema: Schema) -> Optional[type]:
        """The foxglove_schemas_protobuf class for a foxglove.* schema, after checking that the
        file's descriptors agree with the package's."""
        if not schema.name.startswith("foxglove."):
            return None
        short = schema.name.split(".", 1)[1]
        try:
            mod = importlib.import_module(f"foxglove_schemas_protobuf.{short}_pb2")
            cls = getattr(mod, short)
        except (ImportError, AttributeError):
            self.r.fail("foxglove", f"{ch.topic}: {schema.name} is not a Foxglove well-known type "
                        "(foxglove_schemas_protobuf has no such message)")
            return None
        try:
            fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
        except Exception:  # noqa: BLE001 - reported by the decoder already
            return cls
        file_msgs: Dict[str, Any] = {}
        for fd in fds.file:
            def walk(msgs, prefix):
                for mt in msgs:
                    full = f"{prefix}.{mt.name}" if prefix else mt.name
                    file_msgs[full] = mt
                    walk(mt.nested_type, full)
            walk(fd.message_type, fd.package)

        def compare(desc) -> None:
            fm = file_msgs.get(desc.full_name)
            if fm is None:
                self.r.fail("foxglove", f"{ch.topic}: the file's schema lacks {desc.full_name}")
                return
            file_fields = {f.name: f for f in fm.field}
            for f in desc.fields:
                ff = file_fields.pop(f.name, None)
                if ff is None:
                    self.r.warn("foxglove", f"{ch.topic}: {desc.full_name}.{f.name} missing from "
                                "the file's schema (older schema?)")
                elif ff.number != f.number or ff.type != f.type:
                    self.r.fail("foxglove", f"{ch.topic}: {desc.full_name}.{f.name} is field "
                                f"{ff.number} type {ff.type} in the file, {f.number} type {f.type} "
                                "in foxglove_schemas_protobuf")
            for extra in file_fields:
                self.r.warn("foxglove", f"{ch.topic}: {desc.full_name}.{extra} is unknown to "
                            "foxglove_schemas_protobuf (newer schema?)")

        seen = set()

        def walk_desc(desc) -> None:
            if desc.full_name in seen or desc.full_name.startswith("google.protobuf."):
                return
            seen.add(desc.full_name)
            compare(desc)
            for f in desc.fields:
                if f.message_type is not None:
                    walk_desc(f.message_type)

        walk_desc(cls.DESCRIPTOR)
        return cls

    def cross_check_foxglove(self, st: ChannelStats, m: Message, msg: Any) -> None:
        cls = self.fox_classes.get(st.channel.id)
        if cls is None:
            return
        try:
            fmsg = cls.FromString(m.data)
        except Exception as exc:  # noqa: BLE001
            self.r.fail("foxglove", f"{st.channel.topic} @ {fmt_ns(m.log_time)}: "
                        f"{cls.__name__}.FromString failed: {exc}")
            return
        if unknown_field_paths(fmsg):
            self.r.warn("foxglove", f"{st.channel.topic}: fields unknown to "
                        "foxglove_schemas_protobuf")
        a = fmsg.SerializeToString(deterministic=True)
        b = msg.SerializeToString(deterministic=True)
        if a != b:
            self.r.fail("foxglove", f"{st.channel.topic} @ {fmt_ns(m.log_time)}: decoding with "
                        f"foxglove_schemas_protobuf.{cls.__name__} differs from the file's schema")
        elif a != bytes(m.data):
            self.r.warn("encoding", f"{st.channel.topic}: re-encoding does not reproduce the "
                        "message bytes (non-canonical protobuf encoding)")

    def decode_json(self, st: ChannelStats, m: Message) -> None:
        ch, schema = st.channel, st.schema
        if ch.id not in self.json_validators:
            self.json_validators[ch.id] = None
            if schema is None:
                self.r.fail("decode", f"{ch.topic}: JSON channel without a schema (want "
                            "encoding 'jsonschema')")
            elif schema.encoding != "jsonschema":
                self.r.fail("decode", f"{ch.topic}: JSON channel with schema encoding "
                            f"{schema.encoding!r} (want 'jsonschema')")
            else:
                try:
                    sdoc = json.loads(schema.data)
                    vcls = jsonschema.validators.validator_for(
                        sdoc, default=jsonschema.Draft202012Validator)
                    vcls.check_schema(sdoc)
                    self.json_validators[ch.id] = vcls(sdoc)
                except Exception as exc:  # noqa: BLE001
                    self.r.fail("decode", f"{ch.topic}: schema {schema.name!r} is not a valid JSON "
                                f"Schema: {type(exc).__name__}: {exc}")
                else:
                    for p in foxglove_json_schema_problems(sdoc):
                        self.r.warn("foxglove-jsonschema", f"{ch.topic} ({schema.name}): {p}")
        try:
            doc = json.loads(bytes(m.data).decode("utf-8"))
        except Exception as exc:  # noqa: BLE001
            self.r.fail("decode", f"{ch.topic} @ {fmt_ns(m.log_time)}: not UTF-8 JSON: {exc}")
            return
        if not isinstance(doc, dict):
            self.r.fail("decode", f"{ch.topic} @ {fmt_ns(m.log_time)}: JSON message is not an "
                        "object (Foxglove needs an object)")
            return
        validator = self.json_validators.get(ch.id)
        if validator is not None:
            errors = sorted(validator.iter_errors(doc), key=lambda e: list(e.absolute_path))
            for e in errors[:2]:
                where = "/".join(str(p) for p in e.absolute_path) or "<root>"
                self.r.fail("jsonschema", f"{ch.topic} @ {fmt_ns(m.log_time)}: {where}: "
                            f"{e.message[:200]}")
            if errors:
                return
        st.decoded += 1
        self.json_first.setdefault(ch.topic, doc)
        for idx, fields in self.layout_json_for(ch.topic):
            found, value = resolve_field_path(doc, fields)
            if found:
                self.layout_hits[idx] += 1
                kind = self.layout_refs[idx][1]
                if ((kind == "plot" and is_number(value))
                        or (kind == "state" and isinstance(value, (str, int, float, bool))
                            and value is not None)
                        or (kind == "table" and isinstance(value, list))
                        or kind == "raw"):
                    self.layout_good[idx] += 1
        if ch.topic == "/uwb/ranges":
            self.check_ranges(doc, m.log_time)
        elif ch.topic == "/metrics/error":
            self.check_metrics(doc, m.log_time)

    # ---- content: Foxglove messages ---------------------------------------------------------

    def check_stamp(self, topic: str, what: str, ts_msg: Any, has: bool, log_time: int) -> None:
        if not has:
            self.r.render("stamp", f"{topic}: {what} has no timestamp (want log_time)")
            return
        t = stamp_ns(ts_msg)
        if t != log_time:
            self.r.render("stamp", f"{topic} @ {fmt_ns(log_time)}: {what} timestamp "
                          f"{fmt_ns(t)} != log_time (Foxglove places it with the transforms at "
                          "its own timestamp)")

    def check_quat(self, topic: str, what: str, q: Any) -> None:
        n = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
        if not all(math.isfinite(v) for v in (q.x, q.y, q.z, q.w)):
            self.r.render("pose", f"{topic}: {what} quaternion is not finite")
        elif n == 0.0:
            self.r.warn("pose", f"{topic}: {what} quaternion is all zero (unset orientation; "
                        "set w = 1)")
        elif abs(n - 1.0) > QUAT_TOL:
            self.r.render("pose", f"{topic}: {what} quaternion norm {n:.4f} != 1")

    def check_vec(self, topic: str, what: str, v: Any) -> None:
        if not all(math.isfinite(c) for c in (v.x, v.y, v.z)):
            self.r.render("pose", f"{topic}: {what} is not finite")

    def check_pose(self, topic: str, what: str, parent: Any, field: str = "pose") -> None:
        if not parent.HasField(field):
            self.r.warn("pose", f"{topic}: {what} has no pose (identity assumed)")
            return
        p = getattr(parent, field)
        self.check_vec(topic, f"{what} position", p.position)
        if not p.HasField("orientation"):
            self.r.warn("pose", f"{topic}: {what} has no orientation (set w = 1)")
        else:
            self.check_quat(topic, what, p.orientation)

    def check_color(self, topic: str, what: str, prim: Any) -> None:
        colors = list(getattr(prim, "colors", []))
        if colors:
            if all(c.a <= 0.0 for c in colors):
                self.r.render("color", f"{topic}: {what} per-vertex colours all have alpha 0 "
                              "(invisible)")
            return
        if not prim.HasField("color") or prim.color.a <= 0.0:
            self.r.render("color", f"{topic}: {what} colour alpha is 0 (Foxglove draws it fully "
                          "transparent; set a = 1)")

    def check_protobuf_content(self, topic: str, type_name: str, msg: Any, log_time: int) -> None:
        if type_name == "foxglove.FrameTransforms":
            if len(msg.transforms) == 0:
                self.r.fail("tf", f"{topic} @ {fmt_ns(log_time)}: empty FrameTransforms")
            for tr in msg.transforms:
                what = f"{tr.parent_frame_id or '?'}->{tr.child_frame_id or '?'}"
                if not tr.parent_frame_id or not tr.child_frame_id:
                    self.r.render("tf", f"{topic}: transform {what} with an empty frame id")
                    continue
                if tr.parent_frame_id == tr.child_frame_id:
                    self.r.render("tf", f"{topic}: transform {what} to itself")
                    continue
                old = self.tf_parent.get(tr.child_frame_id)
                if old is not None and old != tr.parent_frame_id:
                    self.r.render("tf", f"{topic}: frame {tr.child_frame_id} re-parented "
                                  f"{old} -> {tr.parent_frame_id}")
                self.tf_parent[tr.child_frame_id] = tr.parent_frame_id
                self.tf_frames.update((tr.parent_frame_id, tr.child_frame_id))
                self.check_stamp(topic, f"transform {what}", tr.timestamp,
                                 tr.HasField("timestamp"), log_time)
                self.check_vec(topic, f"transform {what} translation", tr.translation)
                if not tr.HasField("rotation"):
                    self.r.warn("pose", f"{topic}: transform {what} has no rotation (set w = 1)")
                else:
                    self.check_quat(topic, f"transform {what}", tr.rotation)
        elif type_name == "foxglove.PoseInFrame":
            self.frame_uses.append((topic, msg.frame_id, log_time))
            if stamp_ns(msg.timestamp) != log_time:
                self.r.warn("stamp", f"{topic} @ {fmt_ns(log_time)}: pose timestamp "
                            f"{fmt_ns(stamp_ns(msg.timestamp))} != log_time (Foxglove uses it "
                            "when the topic is not frame-locked, and for 'header stamp' plots)")
            self.check_pose(topic, "pose", msg)
        elif type_name == "foxglove.SceneUpdate":
            self.check_scene(topic, msg, log_time)

    def check_scene(self, topic: str, msg: Any, log_time: int) -> None:
        # Foxglove: an entity lives until replaced (same id on the same topic), deleted by a
        # SceneEntityDeletion whose timestamp is later than the entity's, or expired at
        # timestamp + lifetime (lifetime 0 = forever). frame_locked entities are placed with the
        # transforms at the current time; others with the transforms at their own timestamp.
        deletions = []  # (type, id, stamp)
        for d in msg.deletions:
            self.check_stamp(topic, "deletion", d.timestamp, d.HasField("timestamp"), log_time)
            deletions.append((d.type, d.id, stamp_ns(d.timestamp)))
        ids: Dict[str, Tuple[int, int]] = {}  # id -> (stamp, lifetime)
        for e in msg.entities:
            if not e.id:
                self.r.render("scene", f"{topic}: entity without an id (cannot be replaced or "
                              "deleted)")
            if e.id in ids:
                self.r.render("scene", f"{topic} @ {fmt_ns(log_time)}: entity id {e.id!r} twice "
                              "in one update")
            lifetime = (e.lifetime.seconds * 1_000_000_000 + e.lifetime.nanos
                        if e.HasField("lifetime") else 0)
            stamp = stamp_ns(e.timestamp)
            ids[e.id] = (stamp, lifetime)
            self.frame_uses.append((topic, e.frame_id, log_time))
            if e.frame_locked:
                if stamp != log_time and (topic, e.id) not in self.stamp_warned:
                    self.stamp_warned.add((topic, e.id))
                    self.r.warn("stamp", f"{topic}: frame-locked entity {e.id!r} timestamp "
                                f"{fmt_ns(stamp)} != log_time {fmt_ns(log_time)} (placement is "
                                "unaffected; deletions and lifetimes use it; reported once per "
                                "entity)")
            else:
                self.check_stamp(topic, f"entity {e.id!r} (frame_locked false)", e.timestamp,
                                 e.HasField("timestamp"), log_time)
            if lifetime and stamp + lifetime <= log_time:
                self.r.render("scene", f"{topic} @ {fmt_ns(log_time)}: entity {e.id!r} expires "
                              f"at {fmt_ns(stamp + lifetime)}, before it is logged")
            if topic == "/scene/static" and lifetime != 0:
                self.r.render("scene", f"{topic}: entity {e.id!r} has lifetime "
                              f"{fmt_ns(lifetime)}; static obstacles need 0 (forever)")
            n_prims = 0
            for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts",
                         "models"):
                for i, p in enumerate(getattr(e, kind)):
                    n_prims += 1
                    self.check_primitive(topic, f"entity {e.id!r} {kind}[{i}]", kind, p)
            if n_prims == 0:
                self.r.warn("scene", f"{topic}: entity {e.id!r} has no primitives")
        # Entities that vanish from a periodic topic without being deleted stay on screen.
        if topic != "/scene/static":
            live = self.scene_prev.get(topic, {})
            for eid, (stamp, life) in list(live.items()):
                removed = any((dt == 1 or did == eid) and stamp < dstamp
                              for dt, did, dstamp in deletions)
                expired = life != 0 and stamp + life <= log_time
                if removed or expired:
                    del live[eid]
            for eid in list(live):
                if eid in ids:
                    del live[eid]
                    continue
                hint = (" (its deletion's timestamp is not later than the entity's)"
                        if deletions else "")
                self.r.render("scene", f"{topic} @ {fmt_ns(log_time)}: entity {eid!r} is no "
                              "longer sent but neither deleted nor expired: it stays on screen"
                              f"{hint}")
                del live[eid]  # report once
            live.update(ids)
            self.scene_prev[topic] = live

    def check_primitive(self, topic: str, what: str, kind: str, p: Any) -> None:
        if p.HasField("pose"):
            self.check_pose(topic, what, p)
        elif kind != "arrows":
            self.r.warn("pose", f"{topic}: {what} has no pose")
        if kind == "cubes" or kind == "spheres":
            s = p.size
            if not (s.x > 0 and s.y > 0 and s.z > 0):
                self.r.render("scene", f"{topic}: {what} size {s.x},{s.y},{s.z} (must be > 0)")
        elif kind == "cylinders":
            s = p.size
            if not (s.x > 0 and s.y > 0 and s.z > 0):
                self.r.render("scene", f"{topic}: {what} size {s.x},{s.y},{s.z} (must be > 0)")
            if p.bottom_scale <= 0 and p.top_scale <= 0:
                self.r.render("scene", f"{topic}: {what} bottom_scale and top_scale are 0 (a "
                              "zero-radius cylinder; use 1 for a straight cylinder)")
        elif kind == "lines":
            if len(p.points) < 2:
                self.r.render("scene", f"{topic}: {what} has {len(p.points)} points")
            if p.thickness <= 0:
                self.r.render("scene", f"{topic}: {what} thickness {p.thickness} (must be > 0)")
            if p.colors and len(p.colors) != len(p.points):
                self.r.render("scene", f"{topic}: {what} has {len(p.colors)} colours for "
                              f"{len(p.points)} points")
        elif kind == "triangles":
            n = len(p.indices) if len(p.indices) else len(p.points)
            if n == 0 or n % 3:
                self.r.render("scene", f"{topic}: {what} has {n} vertices (want a multiple of 3)")
            if p.colors and len(p.colors) != len(p.points):
                self.r.render("scene", f"{topic}: {what} has {len(p.colors)} colours for "
                              f"{len(p.points)} points")
        elif kind == "texts":
            if not p.text:
                self.r.warn("scene", f"{topic}: {what} has empty text")
            if p.font_size <= 0:
                self.r.render("scene", f"{topic}: {what} font_size {p.font_size} (must be > 0)")
        elif kind == "arrows":
            if p.shaft_length <= 0 and p.head_length <= 0:
                self.r.render("scene", f"{topic}: {what} has zero length")
        if kind == "models":
            if p.override_color:
                self.check_color(topic, what, p)
        else:
            self.check_color(topic, what, p)

    # ---- content: JSON messages -------------------------------------------------------------

    def check_t_s(self, topic: str, doc: Dict[str, Any], log_time: int) -> None:
        t = doc.get("t_s")
        if not is_number(t):
            self.r.fail("json", f"{topic} @ {fmt_ns(log_time)}: t_s is {t!r} (want a number)")
        elif abs(t * 1e9 - log_time) > 1e3:
            self.r.fail("json", f"{topic} @ {fmt_ns(log_time)}: t_s {t} != log_time")

    def check_ranges(self, doc: Dict[str, Any], log_time: int) -> None:
        topic = "/uwb/ranges"
        self.check_t_s(topic, doc, log_time)
        anchors = doc.get("anchors")
        if not isinstance(anchors, list):
            self.r.fail("json", f"{topic} @ {fmt_ns(log_time)}: anchors is not a list")
            return
        if len(anchors) < LAYOUT_ANCHORS:
            self.r.fail("layout", f"{topic} @ {fmt_ns(log_time)}: {len(anchors)} anchors; the "
                        f"layout plots anchors[0..{LAYOUT_ANCHORS - 1}].class")
        for i, a in enumerate(anchors):
            if not isinstance(a, dict):
                self.r.fail("json", f"{topic}: anchors[{i}] is not an object")
                continue
            cls = a.get("class")
            if not isinstance(cls, str) or not cls:
                (self.r.fail if i < LAYOUT_ANCHORS else self.r.warn)(
                    "layout", f"{topic} @ {fmt_ns(log_time)}: anchors[{i}].class is {cls!r} "
                    "(the State Transitions panel wants a string)")
            elif cls not in LINK_CLASSES and cls not in self.unknown_classes:
                self.unknown_classes.add(cls)
                self.r.warn("json", f"{topic}: link class {cls!r} is not one of "
                            f"{sorted(LINK_CLASSES)}")
            if "anchor" in a and a["anchor"] != i:
                self.r.warn("json", f"{topic}: anchors[{i}].anchor is {a['anchor']!r}; the layout "
                            "assumes the list is ordered by anchor index")
            rng = a.get("range_m")  # absent == null (no range)
            if not (rng is None or is_number(rng)):
                self.r.warn("json", f"{topic}: anchors[{i}].range_m is {rng!r}")
            if cls == "lost" and rng is not None:
                self.r.warn("json", f"{topic}: anchors[{i}] is lost but has range_m {rng}")
            err = a.get("error_m")
            if not (err is None or is_number(err)):
                self.r.warn("json", f"{topic}: anchors[{i}].error_m is {err!r}")
            if not is_number(a.get("true_range_m")):
                self.r.warn("json", f"{topic}: anchors[{i}].true_range_m is "
                            f"{a.get('true_range_m', 'missing')!r}")
            fpp = a.get("first_path_power_dbm")  # null when nothing was received
            if not (fpp is None or is_number(fpp)):
                self.r.warn("json", f"{topic}: anchors[{i}].first_path_power_dbm is {fpp!r}")
            comps = a.get("components")
            if isinstance(comps, dict):
                bad = [k for k, v in comps.items() if not is_number(v)]
                if bad:
                    self.r.warn("json", f"{topic}: anchors[{i}].components not numbers: {bad[:4]}")
            elif comps is not None:
                self.r.warn("json", f"{topic}: anchors[{i}].components is not an object")
            crossed = a.get("crossed", [])
            if not isinstance(crossed, list) or not all(
                    isinstance(c, dict) and isinstance(c.get("material"), str)
                    and is_number(c.get("thickness_m")) for c in crossed):
                self.r.warn("json", f"{topic}: anchors[{i}].crossed is not a list of "
                            "{material, thickness_m}")

    def check_metrics(self, doc: Dict[str, Any], log_time: int) -> None:
        topic = "/metrics/error"
        self.check_t_s(topic, doc, log_time)
        truth = doc.get("truth_m")
        if not (isinstance(truth, dict) and all(is_number(truth.get(k)) for k in "xyz")):
            self.r.warn("json", f"{topic}: truth_m is not {{x, y, z}} numbers: {truth!r}"[:200])
        if doc.get("group") not in ERROR_GROUPS:
            self.r.warn("json", f"{topic}: group is {doc.get('group')!r} (want one of "
                        f"{sorted(ERROR_GROUPS)})")
        methods = doc.get("methods")
        if not isinstance(methods, dict):
            self.r.fail("layout", f"{topic} @ {fmt_ns(log_time)}: methods is not an object")
            return
        for name in LAYOUT_METHODS:
            m = methods.get(name)
            if not isinstance(m, dict):
                self.r.fail("layout", f"{topic}: methods.{name} missing (plotted by the layout)")
                continue
            for key in ("error_m", "x_m", "y_m"):
                v = m.get(key)  # absent == null (no estimate)
                if is_number(v):
                    self.layout_values[f"{topic}.methods.{name}.{key}"] += 1
                elif v is not None:
                    self.r.warn("json", f"{topic}: methods.{name}.{key} is {v!r}")
        for name in methods:
            if name not in LAYOUT_METHODS:
                self.r.warn("layout", f"{topic}: methods.{name} is not plotted by "
                            "foxglove/uwbsim-layout.json")

    # ---- layout ------------------------------------------------------------------------------

    def layout_topic(self, path: str) -> Tuple[Optional[str], str]:
        """Split a message path into (recorded topic, rest) by the longest matching topic."""
        best = None
        for ch in self.channels.values():
            t = ch.topic
            if (path == t or path.startswith(t + ".") or path.startswith(t + "[")) and (
                    best is None or len(t) > len(best)):
                best = t
        return best, (path[len(best):] if best else "")

    def layout_json_for(self, topic: str) -> List[Tuple[int, List[Any]]]:
        if topic not in self.layout_json:
            self.layout_json[topic] = []
            for idx, (_pid, kind, path) in enumerate(self.layout_refs):
                if kind not in ("plot", "state", "table", "raw"):
                    continue
                t, rest = self.layout_topic(path)
                if t != topic:
                    continue
                fields = parse_field_path(rest)
                if fields is not None:
                    self.layout_json[topic].append((idx, fields))
        return self.layout_json[topic]

    def layout_check(self) -> None:
        if not self.layout_refs:
            return
        json_topics = {ch.topic for ch in self.channels.values() if ch.message_encoding == "json"}
        for idx, (pid, kind, path) in enumerate(self.layout_refs):
            where = f"{self.layout_name} {pid}"
            if kind == "3d-frame":
                if self.tf_frames and path not in self.tf_frames:
                    self.r.fail("layout", f"{where} follows frame {path!r}, not in /tf")
                continue
            recorded = any(path == ch.topic or path.startswith(ch.topic + ".")
                           for ch in self.channels.values())
            if not recorded and path.startswith(OPTIONAL_LAYOUT_TOPICS):
                continue  # a following robot's topic, in a run whose robot does not follow
            if kind == "3d-topic":
                if not any(ch.topic == path for ch in self.channels.values()):
                    self.r.fail("layout", f"{where} shows topic {path}, not in the recording")
                continue
            topic, rest = self.layout_topic(path)
            if topic is None:
                self.r.fail("layout", f"{where}: {path} names no recorded topic")
                continue
            if topic not in json_topics:
                continue  # protobuf paths: the topic exists; fields are Foxglove's schemas
            if parse_field_path(rest) is None:
                self.r.warn("layout", f"{where}: {path} uses path syntax this checker does not "
                            "evaluate")
                continue
            if self.layout_hits[idx] == 0:
                self.r.fail("layout", f"{where}: {path} resolves in no message (field names "
                            "changed?)")
            elif self.layout_good[idx] == 0:
                want = {"plot": "a number", "state": "a string/number", "table": "an array"}
                self.r.warn("layout", f"{where}: {path} never holds {want.get(kind, 'a value')} "
                            "(the panel stays empty)")

    # ---- pass 2: indexed reader -------------------------------------------------------------

    def indexed_pass(self) -> None:
        try:
            with open(self.path, "rb") as f:
                reader = make_reader(f, validate_crcs=True)
                reader.get_header()
                summary = reader.get_summary()
                if summary is None:
                    self.r.fail("summary", "no summary section (the writer did not finish?)")
                    return
                if summary.statistics is None:
                    self.r.fail("summary", "the summary has no Statistics record")
                if not summary.chunk_indexes:
                    self.r.fail("summary", "no chunk indexes (want a chunked, indexed file)")
                for cid, ch in summary.channels.items():
                    lin = self.channels.get(cid)
                    if lin is None or (lin.topic, lin.schema_id, lin.message_encoding) != (
                            ch.topic, ch.schema_id, ch.message_encoding):
                        self.r.fail("summary", f"summary channel {cid} ({ch.topic}) differs from "
                                    "the data section")
                for cid in self.channels:
                    if cid not in summary.channels:
                        self.r.fail("summary", f"channel {cid} ({self.channels[cid].topic}) is "
                                    "missing from the summary")
                for sid, sc in summary.schemas.items():
                    lin = self.schemas.get(sid)
                    if lin is None or lin.data != sc.data or lin.name != sc.name:
                        self.r.fail("summary", f"summary schema {sid} ({sc.name}) differs from "
                                    "the data section")
                indexed = Counter()
                for _schema, channel, _message in reader.iter_messages(log_time_order=False):
                    indexed[channel.id] += 1
                if indexed != self.linear_counts:
                    self.r.fail("summary", "the chunk indexes do not reach every message: "
                                f"{sum(indexed.values())} via the index, {self.linear_total} in "
                                "file order")
                self.check_statistics(summary.statistics or self.statistics)
                idx_meta = Counter(md.name for md in reader.iter_metadata())
                lin_meta = Counter({k: len(v) for k, v in self.metadata.items()})
                if idx_meta != lin_meta:
                    self.r.fail("summary", f"metadata index lists {dict(idx_meta)}, the file has "
                                f"{dict(lin_meta)}")
        except Exception as exc:  # noqa: BLE001
            self.r.fail("summary", f"indexed reading failed: {type(exc).__name__}: {exc}")

    def check_statistics(self, stats: Optional[Statistics]) -> None:
        if stats is None:
            return
        if stats.message_count != self.linear_total:
            self.r.fail("summary", f"statistics say {stats.message_count} messages, "
                        f"{self.linear_total} were read")
        for cid in set(stats.channel_message_counts) | set(self.linear_counts):
            a, b = stats.channel_message_counts.get(cid, 0), self.linear_counts.get(cid, 0)
            if a != b:
                topic = self.channels[cid].topic if cid in self.channels else f"channel {cid}"
                self.r.fail("summary", f"{topic}: statistics say {a} messages, {b} were read")
        times = [t for st in self.stats.values() for t in (st.first_log_time, st.last_log_time)
                 if t is not None]
        if times:
            lo = min(min(st.log_times) for st in self.stats.values() if st.log_times)
            hi = max(times)
            if (stats.message_start_time, stats.message_end_time) != (lo, hi):
                self.r.fail("summary", f"statistics time range {stats.message_start_time}.."
                            f"{stats.message_end_time} != messages {lo}..{hi}")
        if stats.channel_count != len(self.channels):
            self.r.fail("summary", f"statistics channel_count {stats.channel_count} != "
                        f"{len(self.channels)}")
        if stats.schema_count != len(self.schemas):
            self.r.fail("summary", f"statistics schema_count {stats.schema_count} != "
                        f"{len(self.schemas)}")
        n_meta = sum(len(v) for v in self.metadata.values())
        if stats.metadata_count != n_meta:
            self.r.fail("summary", f"statistics metadata_count {stats.metadata_count} != {n_meta}")

    # ---- whole-file checks ------------------------------------------------------------------

    def topics_check(self) -> None:
        by_topic: Dict[str, List[Channel]] = defaultdict(list)
        for ch in self.channels.values():
            by_topic[ch.topic].append(ch)
        for topic, chans in by_topic.items():
            if len(chans) > 1:
                self.r.fail("topics", f"{topic} has {len(chans)} channels")
        for pattern in self.expect_topics:
            matched = [t for t in by_topic if topic_matches(t, pattern)]
            if not matched:
                self.r.fail("topics", f"expected topic {pattern} is missing")
            for t in matched:
                if not any(self.stats.get(c.id) and self.stats[c.id].count for c in by_topic[t]):
                    self.r.fail("topics", f"topic {t} has no messages")
        for topic, chans in by_topic.items():
            ch = chans[0]
            schema = self.schemas.get(ch.schema_id)
            for pattern, s_enc, s_name, m_enc in EXPECTED_SCHEMAS:
                if not topic_matches(topic, pattern):
                    continue
                got = (schema.encoding if schema else "", schema.name if schema else "",
                       ch.message_encoding)
                if got[0] != s_enc or got[2] != m_enc or (s_name and got[1] != s_name):
                    self.r.fail("topics", f"{topic}: schema {got[1] or '<none>'} ({got[0] or '-'}"
                                f", messages {got[2]}), want {s_name or 'a JSON Schema'} "
                                f"({s_enc}, messages {m_enc})")
                break

        count = {t: sum(self.stats[c.id].count for c in chans if c.id in self.stats)
                 for t, chans in by_topic.items()}
        times = {t: [x for c in chans if c.id in self.stats for x in self.stats[c.id].log_times]
                 for t, chans in by_topic.items()}
        all_times = [x for v in times.values() for x in v]
        start = min(all_times) if all_times else 0

        if "/scene/static" in count:
            n = count["/scene/static"]
            if n != 1:
                self.r.fail("topics", f"/scene/static has {n} messages (want exactly 1)")
            if times["/scene/static"]:
                t0 = min(times["/scene/static"])
                if t0 > start:
                    self.r.fail("topics", f"/scene/static is at {fmt_ns(t0)}, after the recording "
                                f"starts ({fmt_ns(start)}): no obstacles until then")
                elif t0 != 0:
                    self.r.warn("topics", f"/scene/static at log_time {t0} (spec: 0)")

        present = [t for t in PER_UPDATE_TOPICS if t in count]
        if present and getattr(self, "complete", True):
            ref = "/uwb/ranges" if "/uwb/ranges" in present else present[0]
            ref_times = times[ref]
            for t in present:
                if count[t] != count[ref]:
                    self.r.fail("topics", f"{t} has {count[t]} messages, {ref} has {count[ref]} "
                                "(want one per update on each)")
                elif times[t] != ref_times:
                    self.r.warn("topics", f"{t} is not logged at the same times as {ref}")
            ref_set = set(ref_times)
            for t in count:
                if topic_matches(t, "/estimate/*"):
                    if count[t] > count[ref]:
                        self.r.fail("topics", f"{t} has {count[t]} messages, more than the "
                                    f"{count[ref]} updates")
                    if not set(times[t]) <= ref_set:
                        self.r.warn("topics", f"{t} has messages at times without an update")

    def metadata_check(self) -> None:
        def one(name: str, keys: List[str]) -> Optional[Dict[str, str]]:
            recs = self.metadata.get(name, [])
            if not recs:
                self.r.fail("metadata", f"no metadata record {name!r}")
                return None
            if len(recs) > 1:
                self.r.fail("metadata", f"{len(recs)} metadata records named {name!r}")
            md = recs[-1]
            missing = [k for k in keys if k not in md]
            if missing:
                self.r.fail("metadata", f"{name!r} lacks keys {missing}")
            return md

        md = one("uwbsim", UWBSIM_META_KEYS)
        end = self.metadata.get(END_META, [{}])[-1]
        if len(self.metadata.get(END_META, [])) > 1:
            self.r.fail("metadata", f"{len(self.metadata[END_META])} metadata records named "
                        f"{END_META!r}")
        holder = END_META if "complete" in end else "uwbsim"
        complete = end.get("complete", (md or {}).get("complete"))
        if complete is None:
            self.r.fail("metadata", f"no 'complete' key in 'uwbsim' or {END_META!r}: cannot tell "
                        "whether the recording finished")
        elif complete != "true":
            self.r.fail("metadata", f"{holder}.complete is {complete!r}: the recording did not "
                        "finish")
        if end:
            try:
                updates = int(end["updates"]) if "updates" in end else None
                planned = int(end["planned_updates"]) if "planned_updates" in end else None
            except ValueError:
                self.r.fail("metadata", f"{END_META}: updates/planned_updates are not integers")
                updates = planned = None
            if updates is not None and planned is not None and updates != planned:
                self.r.fail("metadata", f"{END_META}: {updates} of {planned} planned updates")
            n = sum(st.count for st in self.stats.values() if st.channel.topic == "/uwb/ranges")
            if updates is not None and "/uwb/ranges" in self.json_first and n != updates:
                self.r.fail("metadata", f"{END_META}.updates is {updates}, /uwb/ranges has {n} "
                            "messages")
            last = end.get("last_update_s")
            ends = [st.last_log_time for st in self.stats.values()
                    if st.channel.topic == "/uwb/ranges" and st.last_log_time is not None]
            if last is not None and ends:
                try:
                    if abs(float(last) * 1e9 - max(ends)) > 1e3:
                        self.r.warn("metadata", f"{END_META}.last_update_s {last} != last "
                                    f"/uwb/ranges at {fmt_ns(max(ends))}")
                except ValueError:
                    self.r.warn("metadata", f"{END_META}.last_update_s {last!r} is not a number")
        if md is not None:
            if "seed" in md:
                try:
                    int(md["seed"])
                except ValueError:
                    self.r.fail("metadata", f"uwbsim.seed {md['seed']!r} is not an integer")
            if "duration_s" in md:
                try:
                    dur = float(md["duration_s"])
                except ValueError:
                    self.r.fail("metadata", f"uwbsim.duration_s {md['duration_s']!r} is not a "
                                "number")
                else:
                    ends = [st.last_log_time for st in self.stats.values() if st.last_log_time]
                    if ends and max(ends) > dur * 1e9 + 1e6:
                        self.r.warn("metadata", f"messages run to {fmt_ns(max(ends))}, past "
                                    f"duration_s {dur}")
            for key in ("version", "command_line", "world_text"):
                if key in md and not md[key].strip():
                    self.r.warn("metadata", f"uwbsim.{key} is empty")
        loc = one("uwbsim.localizer", LOCALIZER_META_KEYS)
        if loc is not None:
            for key in ("anchors_json", "calibration_json"):
                if key in loc:
                    try:
                        json.loads(loc[key])
                    except ValueError as exc:
                        self.r.fail("metadata", f"uwbsim.localizer.{key} is not JSON: {exc}")
            if "tag_height_m" in loc:
                try:
                    float(loc["tag_height_m"])
                except ValueError:
                    self.r.fail("metadata", f"uwbsim.localizer.tag_height_m "
                                f"{loc['tag_height_m']!r} is not a number")
            est = loc.get("estimators", "")
            for ch in self.channels.values():
                if topic_matches(ch.topic, "/estimate/*"):
                    name = ch.topic.rsplit("/", 1)[1]
                    if name not in est:
                        self.r.warn("metadata", f"{ch.topic}: {name!r} not listed in "
                                    f"uwbsim.localizer.estimators ({est!r})")

    def frames_check(self) -> None:
        if not self.tf_frames:
            return
        # Cycles
        for child in self.tf_parent:
            seen, node = set(), child
            while node in self.tf_parent:
                if node in seen:
                    self.r.render("tf", f"transform cycle through {node}")
                    break
                seen.add(node)
                node = self.tf_parent[node]
        roots = {f for f in self.tf_frames if f not in self.tf_parent}
        if len(roots) > 1:
            self.r.render("tf", f"/tf has {len(roots)} roots {sorted(roots)}: frames in different "
                          "trees cannot be drawn together")
        for want in ("world", "base_link"):
            if want not in self.tf_frames:
                self.r.render("tf", f"frame {want!r} is not in /tf (the layout follows base_link)")
        reported = set()
        for topic, frame, t in self.frame_uses:
            if not frame:
                key = (topic, "")
                if key not in reported:
                    reported.add(key)
                    self.r.render("frames", f"{topic}: empty frame_id")
            elif frame not in self.tf_frames and (topic, frame) not in reported:
                reported.add((topic, frame))
                self.r.render("frames", f"{topic}: frame_id {frame!r} is not in /tf (known: "
                              f"{', '.join(sorted(self.tf_frames))})")

    # ---- run --------------------------------------------------------------------------------

    def run(self) -> int:
        if not os.path.isfile(self.path):
            sys.stderr.write(f"check_recording: {self.path}: no such file\n")
            return 2
        if os.path.getsize(self.path) == 0:
            self.r.fail("container", "empty file")
            return self.finish()
        try:
            with open(self.path, "rb") as f:
                magic = f.read(8)
            if magic != b"\x89MCAP0\r\n":
                self.r.fail("container", f"not an MCAP file (magic {magic!r})")
                return self.finish()
        except OSError as exc:
            sys.stderr.write(f"check_recording: {self.path}: {exc}\n")
            return 2
        with open(self.path, "rb") as f:
            f.seek(max(0, os.path.getsize(self.path) - 8))
            tail = f.read(8)
        if tail != b"\x89MCAP0\r\n":
            self.r.fail("container", "the file does not end with the MCAP magic: it is truncated "
                        "(the writer did not finish: crash, kill, or still recording?)")
        complete = self.linear_pass()
        self.complete = complete
        self.indexed_pass()
        if complete and self.statistics is None and not any(
                k[1] == "summary" for k in self.r._items):
            self.r.fail("summary", "no Statistics record")
        for st in self.stats.values():
            if st.decoded != st.count:
                self.r.fail("decode", f"{st.channel.topic}: {st.count - st.decoded} of {st.count} "
                            "messages did not decode")
        self.topics_check()
        if "/metrics/error" in self.json_first:
            for name in LAYOUT_METHODS:
                path = f"/metrics/error.methods.{name}.error_m"
                if self.layout_values[path] == 0:
                    self.r.warn("layout", f"{path} never has a value: its plot line is empty")
        self.metadata_check()
        self.frames_check()
        self.layout_check()
        return self.finish()

    def summary_lines(self) -> List[str]:
        rows = []
        for st in sorted(self.stats.values(), key=lambda s: s.channel.topic):
            schema = st.schema
            sname = f"{schema.name} [{schema.encoding}]" if schema else "<no schema>"
            rows.append((st.channel.topic, sname, st.count))
        for ch in self.channels.values():
            if ch.id not in self.stats:
                schema = self.schemas.get(ch.schema_id)
                sname = f"{schema.name} [{schema.encoding}]" if schema else "<no schema>"
                rows.append((ch.topic, sname, 0))
        if not rows:
            return []
        w1 = max(len(r[0]) for r in rows)
        w2 = max(len(r[1]) for r in rows)
        return [f"  {t:<{w1}}  {s:<{w2}}  {n:>7}" for t, s, n in sorted(rows)]

    def finish(self) -> int:
        out = sys.stdout
        size = os.path.getsize(self.path) if os.path.exists(self.path) else 0
        out.write(f"{self.path}: {size} bytes, {self.linear_total} messages, "
                  f"{len(self.channels)} channels\n")
        for line in self.summary_lines():
            out.write(line + "\n")
        self.r.print(out)
        fails, warns = self.r.count("FAIL"), self.r.count("WARN")
        verdict = "FAILED" if fails else "OK"
        out.write(f"{verdict}: {self.path}: {fails} failure(s), {warns} warning(s)\n")
        return 1 if fails else 0


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("file", help="MCAP recording to check")
    ap.add_argument("--expect-topics", nargs="+", metavar="TOPIC", default=None,
                    help="topics (or globs like '/estimate/*') that must be present; default: "
                    + " ".join(DEFAULT_TOPICS))
    ap.add_argument("--layout", metavar="LAYOUT.json", default=None,
                    help="a Foxglove layout (e.g. foxglove/uwbsim-layout.json): check that every "
                    "topic, frame and message path it uses exists in the recording")
    ap.add_argument("--strict", action="store_true", help="treat warnings as failures")
    ap.add_argument("--lenient", action="store_true",
                    help="report Foxglove rendering problems (stamps, colours, frames) as "
                    "warnings instead of failures")
    args = ap.parse_args(argv)
    report = Report(strict=args.strict, lenient=args.lenient)
    topics = args.expect_topics if args.expect_topics is not None else DEFAULT_TOPICS
    layout = None
    if args.layout:
        try:
            with open(args.layout, encoding="utf-8") as f:
                layout = json.load(f)
        except (OSError, ValueError) as exc:
            sys.stderr.write(f"check_recording: cannot read layout {args.layout}: {exc}\n")
            return 2
        if not isinstance(layout, dict) or "configById" not in layout or "layout" not in layout:
            sys.stderr.write(f"check_recording: {args.layout} is not a Foxglove layout "
                             "(no configById/layout)\n")
            return 2
    try:
        return Checker(args.file, topics, report, layout,
                       os.path.basename(args.layout or "")).run()
    except InternalError as exc:
        import traceback

        traceback.print_exception(exc.__cause__ or exc)
        sys.stderr.write("check_recording: internal error (a bug in the checker, not a finding "
                         "about the file)\n")
        return 2


if __name__ == "__main__":
    sys.exit(main())
