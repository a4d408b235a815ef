#!/usr/bin/env python3
"""Draw an asset export's ``segments.geojson`` plainly: km along the line on x, one lane per
source and date (measured, predicted, forecast), each segment a bar over the chainage it covers
coloured by its quality class, each isolated defect a point at its peak.

Run from the repository root::

    python tools/plot_asset_export.py EXPORT/segments.geojson --out docs/img/asset_export_field_synthetic.png
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

COLOURS = {"ok": "#2e7d32", "alert": "#f9a825", "intervention": "#c62828", "immediate_action": "#4a0000"}
MARKERS = {"AL": "o", "IL": "s", "IAL": "D"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("geojson", help="segments.geojson of track-twin export")
    ap.add_argument("--out", required=True, help="figure file (PNG)")
    args = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    doc = json.loads(Path(args.geojson).read_text(encoding="utf-8"))
    feats = [f["properties"] for f in doc["features"]]
    segs = [p for p in feats if p["kind"] == "segment"]
    excs = [p for p in feats if p["kind"] == "exception"]
    order = {"measured": 0, "predicted": 1, "forecast": 2}
    lanes = sorted({(p["source"], p["date"] or "", p["load_cycles"]) for p in segs},
                   key=lambda k: (order.get(k[0], 3), k[1], k[2]))
    lane = {k: i for i, k in enumerate(lanes)}
    fig, ax = plt.subplots(figsize=(8.0, 0.45 * len(lanes) + 1.6))
    for p in segs:
        y = lane[(p["source"], p["date"] or "", p["load_cycles"])]
        ax.barh(y, p["covered_km_to"] - p["covered_km_from"], left=p["covered_km_from"], height=0.6,
                color=COLOURS[p["quality_class"]], edgecolor="black", linewidth=0.5)
    for e in excs:
        key = next((k for k in lanes if k[0] == e["source"] and k[1] == (e["date"] or "") and k[2] == e["load_cycles"]),
                   None)
        if key is not None:
            ax.plot(e["peak_km"], lane[key], MARKERS[e["limit_class"]], color="black", markersize=6)
    bounds = sorted({p[c] for p in segs for c in ("km_from", "km_to")})
    for b in bounds:
        ax.axvline(b, color="grey", linewidth=0.5, linestyle=":")
    ax.set_yticks(range(len(lanes)), [f"{s} {d or f'N={n:,.0f}'}" for s, d, n in lanes])
    ax.invert_yaxis()
    lo = min(p["covered_km_from"] for p in segs)
    hi = max(p["covered_km_to"] for p in segs)
    ax.set_xlim(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
    ax.set_xlabel(f"chainage, km (line {segs[0]['line_id']}, track {segs[0]['track_id']})")
    handles = [Patch(color=c, label=k) for k, c in COLOURS.items() if any(p["quality_class"] == k for p in segs)]
    handles += [Line2D([], [], marker=m, color="black", linestyle="", label=f"isolated defect ({k})")
                for k, m in MARKERS.items() if any(e["limit_class"] == k for e in excs)]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False)
    ax.set_title("segment condition (EN 13848-5 class) and isolated defects, from segments.geojson", fontsize=10)
    fig.tight_layout(rect=(0, 0.6 / fig.get_figheight(), 1, 1))
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out} ({len(segs)} segment rows, {len(excs)} defects, {len(lanes)} lanes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
