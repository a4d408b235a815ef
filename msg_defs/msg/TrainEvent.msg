# One train over the section as an axle counter / weigh-in-motion station saw it.
# These are the real traffic: every axle passage is one load cycle N of the settlement law.
# Published reliable, volatile on /field/train_events (one message per train).

std_msgs/Header header      # stamp: time the leading axle passed the detector (UTC); frame_id: "line"
string train_type           # train type or class, e.g. "S103"
float64 speed_m_s           # train speed [m/s], > 0, travel in the direction of ascending chainage
float64 detector_chainage_m # chainage of the detector that timed the train [m]; NaN when unknown

float64[] axle_position_m   # distance of each axle behind the leading axle [m], >= 0, ascending
                            # (the first is 0); its length is the number of axles = load cycles
float64[] static_axle_load_n  # static load of each axle (both wheels) [N], positive DOWN, > 0,
                              # same length as axle_position_m
