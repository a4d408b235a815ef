# One measured track-geometry survey (inspection car or trolley) of longitudinal level.
# Published latched (reliable, transient-local) on /field/survey: one message per survey.
# Chainage is the position along the line [m] (km x 1000), strictly ascending, in the line's own
# referencing (not the model's x, which starts at 0 at the section start).
# Levels are positive UP (a settled sleeper lowers the level); NaN marks a missing sample.

std_msgs/Header header      # stamp: the survey date at 00:00 UTC; frame_id: "line"
string line_id              # identifier of the line, e.g. "LAV-MAD-SEV"
string track_id             # identifier of the track on the line, e.g. "1"
string date                 # ISO 8601 date of the survey (YYYY-MM-DD), "" when unknown
string source               # provenance: car, run, file it was imported from
float64 step_m              # nominal sampling step of the survey [m], > 0

float64[] chainage_m        # chainage of each sample [m], strictly ascending
float64[] left_level_m      # longitudinal level of the left rail [m], positive UP, NaN = missing;
                            # empty when the left rail was not measured, else length of chainage_m
float64[] right_level_m     # same for the right rail [m], positive UP; empty when not measured
