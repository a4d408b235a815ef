"""Asset-management export: the twin's results on the line's chainage, for maintenance planners.

What it is for: placing the section on its line (line and track identity, the chainage of the
model's x = 0 and its direction, an optional WGS84 alignment polyline), turning a prediction
into a per-segment condition table, an isolated-defect (exception) list and a merged
maintenance proposal keyed by line, track and km, and writing them as CSV and GeoJSON, every
file complete or not at all.

Pure (no ROS, no mcap, no matplotlib); of the package it imports only :mod:`track_twin.core`
(and may import :mod:`track_twin.field` and :mod:`track_twin.calibration`).
"""
