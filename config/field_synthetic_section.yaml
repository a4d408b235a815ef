# Section identity of the committed synthetic field run (bags/field_synthetic), for
# `track-twin export`: its surveys name line LGV-SYNTH, track 1, chainage 98 000-98 090 m.
# The run has no real location: the alignment is illustrative (three WGS84 vertices, ~210 m).
section:
  line_id: LGV-SYNTH
  track_id: "1"
  km_at_x0: 98.0          # the replay's x = 0 is the first survey's first chainage
  direction: up
  alignment_crs: EPSG:4326
  alignment_start_km: 97.95
  alignment: [[9.98, 53.55], [9.9812, 53.5505], [9.9830, 53.5511]]
