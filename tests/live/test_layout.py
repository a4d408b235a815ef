"""The Foxglove layout shipped in config/: every panel in the tree, every message path real.

A path ``/topic.field`` must name a twin topic and a field of its message definition (read from
the installed ``.msg`` text the bridge advertises), so a renamed field breaks this test, not the
layout in a user's Foxglove.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from track_twin.bag.schema import message_definition
from track_twin.nodes.topics import TOPICS

LAYOUT = Path(__file__).resolve().parents[2] / "config" / "foxglove_layout.json"


def _fields(type_name: str) -> dict[str, str]:
    """Top-level fields of a message: name -> type (the definition's first section)."""
    first = message_definition(type_name).split("=" * 80)[0]
    out = {}
    for raw in first.splitlines():
        line = raw.split("#", 1)[0].strip()
        if line and "=" not in line.split()[1 if len(line.split()) > 1 else 0]:
            ftype, name = line.split()[:2]
            out[name] = ftype
    return out


def _leaves(tree) -> list[str]:
    if isinstance(tree, str):
        return [tree]
    return _leaves(tree["first"]) + _leaves(tree["second"])


def test_layout_panels_and_paths():
    layout = json.loads(LAYOUT.read_text())
    assert sorted(_leaves(layout["layout"])) == sorted(layout["configById"])
    types = {"/" + t.name.lstrip("/"): t.type for t in TOPICS}
    paths = []
    for pid, cfg in layout["configById"].items():
        paths += [p["value"] for p in cfg.get("paths", [])]
        if "xAxisPath" in cfg:
            paths.append(cfg["xAxisPath"]["value"])
        for key in ("topicPath", "topicToRender"):
            if key in cfg:
                assert cfg[key] in types, (pid, cfg[key])
    assert len(paths) >= 10
    wanted = {"/track/settlement.settlement_max_m", "/track/quality.d1_max_m", "/train/passage.contact_force_n",
              "/track/quality.segment_sd_m"}
    assert wanted <= set(paths)
    for path in paths:
        m = re.fullmatch(r"(/[a-z_/]+)\.([a-z0-9_]+)", path)
        assert m, path
        topic, field = m.groups()
        assert topic in types, path
        fields = _fields(types[topic])
        assert field in fields, (path, sorted(fields))
        assert fields[field].startswith(("float64", "uint32")), (path, fields[field])  # plottable numbers
