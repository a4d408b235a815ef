# Layout of a survey export for `track-twin survey import FILE --format THIS.yaml --out S.csv`.
# This one describes a GBK-encoded export of an inspection car: two header lines (a title,
# then the column names in Chinese), blank-separated columns, chainage split into a km and a
# metre column, descending chainage, left/right longitudinal level in mm, positive up:
#
#   轨检车 2026-03-02 上行线 高低
#   公里 米 左高低 右高低 速度
#   99 999.75 1.23 0.98 160
#   99 999.50 1.31 -9999 160
#   ...
#
# Every key is listed; the ones marked "default" may be left out. Unknown keys are errors.

encoding: gbk             # any Python codec: utf-8 (default), gbk, gb18030, latin-1, cp1252, shift_jis ...
delimiter: whitespace     # one character ("," default, ";", "\t", "|") or `whitespace` (runs of blanks/tabs)
header_rows: 2            # lines before the first data row, skipped (default 0)
names_row: 2              # which of those lines (1-based) holds the column names; needed for named columns
# comment: "#"            # lines starting with this are skipped anywhere (default: none)

# A COLUMN is a 0-based index (0, 1, ...) or a name exactly as in the names_row line.
chainage:                 # {m: COLUMN}, {km: COLUMN} or {km: COLUMN, m: COLUMN}: chainage = 1000 km + m
  km: 公里
  m: 米
levels:                   # {left: COLUMN, right: COLUMN}; leave one out if that rail was not measured
  left: 左高低
  right: 右高低
level_unit: mm            # mm or m (default m)
level_sign: up            # up (positive up, as the twin) or down (default up)
missing: ["-9999"]        # cell texts meaning "no sample", besides empty cells and nan (default none)
# step_m: 0.25            # nominal sampling step, m (default: the median spacing in the file)
max_gap_m: 1.0            # a chainage jump (rows missing) up to this is written as NaN samples and
                          # listed; a longer one is an error naming the lines (default 1.0 m)

metadata:                 # written into the survey CSV header; the command line overrides each
  line_id: LAV-MAD-SEV
  track_id: "1"
  date: 2026-03-02        # ISO date
  source: inspection car, run 08:14   # default: the file name
